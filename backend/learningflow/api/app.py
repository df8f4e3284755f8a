"""The FastAPI application: routes, static assets served locally, clear errors."""

from __future__ import annotations

from contextlib import asynccontextmanager

from fastapi import Depends, FastAPI, Request
from fastapi.exception_handlers import http_exception_handler
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse, Response
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.middleware.gzip import GZipMiddleware

from learningflow import __version__
from learningflow.api import auth
from learningflow.api.error_pages import error_page, wants_page
from learningflow.api.headers import SecurityHeaders
from learningflow.api.invalid import invalid_request
from learningflow.api.routes import (
    admin_pages,
    docs,
    evaluations,
    events,
    experiment_pages,
    experiments,
    pages,
    preferences,
    proposals,
    reports,
    review,
    runs,
    users,
)
from learningflow.api.routes import auth as auth_routes
from learningflow.api.static_files import HashedStatic
from learningflow.reward.check import dry_run_pool
from learningflow.runs import WorkflowError
from learningflow.schemas import Health, Scenarios
from learningflow.settings import get_settings
from learningflow.sim.curriculum import all_cell_keys
from learningflow.sim.scenarios import SCENARIOS


@asynccontextmanager
async def _warm_sandbox(_app: FastAPI):
    """Start the warm dry-run children with the server: a reviewer's first edit check skips the cold start."""
    dry_run_pool().fill()
    yield


def create_app() -> FastAPI:
    # Every route passes the role check of learningflow.auth.policy (public, viewer, reviewer or admin).
    app = FastAPI(
        lifespan=_warm_sandbox,
        title="LearningFlow Studio",
        version=__version__,
        dependencies=[Depends(auth.authorize)],
        openapi_url=None,  # served by routes.docs, signed in; no CDN-based docs pages
        docs_url=None,
        redoc_url=None,
    )
    auth.install(app)
    app.add_middleware(SecurityHeaders)

    app.add_exception_handler(RequestValidationError, invalid_request)

    @app.exception_handler(WorkflowError)
    async def _workflow_error(request: Request, exc: WorkflowError) -> Response:
        if wants_page(request):  # /runs/999 in the address bar: a page saying so
            return error_page(request, exc.status_code, [str(exc)])
        return JSONResponse(status_code=exc.status_code, content=exc.payload())

    @app.exception_handler(StarletteHTTPException)
    async def _http_error(request: Request, exc: StarletteHTTPException) -> Response:
        if wants_page(request):  # an unknown address, a method a page does not take
            return error_page(request, exc.status_code, [f"{request.url.path}: {exc.detail}"])
        return await http_exception_handler(request, exc)

    @app.get("/health", tags=["meta"], response_model=Health)
    def health() -> dict:
        return {"status": "ok", "version": __version__}

    @app.get("/api/scenarios", tags=["meta"], response_model=Scenarios)
    def scenarios() -> dict:
        return {"scenarios": list(SCENARIOS), "cells": all_cell_keys()}

    for router in (
        runs.router,
        evaluations.router,
        proposals.router,
        preferences.router,
        review.router,
        reports.router,
        events.router,
        pages.router,
        experiments.router,
        experiment_pages.router,
    ):
        app.include_router(router)
    for router in (auth_routes.router, users.router, admin_pages.router, docs.router):
        app.include_router(router)
    app.mount("/static", HashedStatic(directory=get_settings().frontend_dir / "static"), name="static")
    # pages, JSON and scripts compressed (level 6: most of 9's gain for far less CPU); SSE streams are left alone
    app.add_middleware(GZipMiddleware, minimum_size=1000, compresslevel=6)
    return app
