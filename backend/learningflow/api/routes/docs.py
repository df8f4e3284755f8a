"""The OpenAPI schema behind the same sign-in as everything else (FastAPI's own docs routes are public)."""

from __future__ import annotations

from fastapi import APIRouter, Request

router = APIRouter(include_in_schema=False)


@router.get("/openapi.json")
def openapi(request: Request) -> dict:
    return request.app.openapi()
