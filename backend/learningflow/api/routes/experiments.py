"""JSON API of experiments (create, list, read, pause / resume / stop as a whole), their one event stream,
and their report exports."""

from __future__ import annotations

import asyncio
import json
from typing import Annotated

from fastapi import APIRouter, Header, Request
from fastapi.responses import HTMLResponse, JSONResponse, PlainTextResponse, Response
from sqlmodel import Session, col, func, select
from sse_starlette.sse import EventSourceResponse
from starlette.concurrency import run_in_threadpool

from learningflow.api.deps import ActorDep, DispatcherDep, SessionDep
from learningflow.experiments import results
from learningflow.experiments.lifecycle import control_experiment, create_experiment, get_experiment
from learningflow.reports import experiment as report
from learningflow.reports.export import to_pdf
from learningflow.schemas import (
    ExperimentAction,
    ExperimentControlResult,
    ExperimentCreate,
    ExperimentDetail,
    ExperimentView,
)
from learningflow.store.db import get_engine
from learningflow.store.models import Run, RunEvent

router = APIRouter(tags=["experiments"])
POLL_S = 1.0  # s between reads of the experiment's runs while its stream is open
SETTLED = ("done", "stopped")


@router.get("/api/experiments", response_model=list[ExperimentView])
def list_experiments(session: SessionDep) -> list[dict]:
    return report.list_experiments(session)


@router.post("/api/experiments", status_code=201, response_model=ExperimentView)
def start_experiment(data: ExperimentCreate, actor: ActorDep, dispatcher: DispatcherDep, session: SessionDep) -> dict:
    """Create every run of the grid (one transaction) and queue them over the workers."""
    experiment = create_experiment(data, actor, dispatcher)
    return report.experiment_summary(experiment, results.run_states(session, experiment.id))


@router.get("/api/experiments/{experiment_id}", response_model=ExperimentDetail)
def read_experiment(experiment_id: int, session: SessionDep) -> dict:
    return report.experiment_data(session, experiment_id)


@router.post("/api/experiments/{experiment_id}/control", response_model=ExperimentControlResult)
def control(experiment_id: int, body: ExperimentAction, actor: ActorDep, dispatcher: DispatcherDep) -> dict:
    """Pause, resume or stop every run still training (each at its next stage boundary, as for one run)."""
    return control_experiment(experiment_id, body.action, actor, dispatcher)


def changes(experiment_id: int, after: int) -> tuple[dict | None, int, str]:
    """The runs whose events are newer than `after` (all of them when `after` is 0), the newest event id and
    the experiment's state."""
    with Session(get_engine()) as session:
        ids = select(Run.id).where(Run.experiment_id == experiment_id)
        newest = session.exec(select(func.max(RunEvent.id)).where(col(RunEvent.run_id).in_(ids))).one() or 0
        state = results.status(results.run_states(session, experiment_id))
        if newest <= after:
            return None, after, state
        query = select(Run).where(Run.experiment_id == experiment_id)
        if after:
            changed = select(RunEvent.run_id).where(RunEvent.id > after, col(RunEvent.run_id).in_(ids))
            query = query.where(col(Run.id).in_(changed))
        run_list = list(session.exec(query.order_by(Run.id)).all())
        evaluated = set(results.latest_evaluations(session, [r.id for r in run_list]))
        payload = {"status": state, "runs": [results.run_progress(r, r.id in evaluated) for r in run_list]}
        return payload, newest, state


@router.get("/api/experiments/{experiment_id}/events", response_class=EventSourceResponse)
async def experiment_events(
    experiment_id: int,
    request: Request,
    session: SessionDep,
    after: int = 0,
    last_event_id: Annotated[str | None, Header()] = None,
) -> EventSourceResponse:
    """One stream for every run of the experiment: a `runs` event with the runs that changed (all of them
    first when `after` is 0), `end` once the experiment is done or stopped."""
    get_experiment(session, experiment_id)
    session.close()  # a stream lives for hours, the pool has a handful of connections
    start = int(last_event_id) if last_event_id and last_event_id.isdigit() else after

    async def stream():
        last = start
        while not await request.is_disconnected():
            payload, last_new, state = await run_in_threadpool(changes, experiment_id, last)
            if payload is not None:
                last = last_new
                yield {"id": str(last), "event": "runs", "data": json.dumps(payload)}
            elif state in SETTLED:
                yield {"event": "end", "data": json.dumps({"status": state})}
                return
            await asyncio.sleep(POLL_S)

    return EventSourceResponse(stream(), ping=15)


def _name(experiment_id: int, ext: str) -> dict:
    return {"Content-Disposition": f'attachment; filename="learningflow-experiment-{experiment_id}.{ext}"'}


@router.get("/experiments/{experiment_id}/report.json")
def report_json(experiment_id: int, session: SessionDep) -> JSONResponse:
    return JSONResponse(report.experiment_data(session, experiment_id), headers=_name(experiment_id, "json"))


@router.get(
    "/experiments/{experiment_id}/report.md",
    response_class=PlainTextResponse,
    responses={200: {"content": {"text/markdown": {}}}},
)
def report_md(experiment_id: int, session: SessionDep) -> PlainTextResponse:
    text = report.to_markdown(report.experiment_data(session, experiment_id))
    return PlainTextResponse(text, media_type="text/markdown; charset=utf-8", headers=_name(experiment_id, "md"))


@router.get("/experiments/{experiment_id}/report.html", response_class=HTMLResponse)
def report_html(experiment_id: int, session: SessionDep) -> HTMLResponse:
    html = report.to_html(report.experiment_data(session, experiment_id))
    return HTMLResponse(html, headers=_name(experiment_id, "html"))


@router.get(
    "/experiments/{experiment_id}/report.pdf",
    response_class=Response,
    responses={200: {"content": {"application/pdf": {}}}},
)
def report_pdf(experiment_id: int, session: SessionDep) -> Response:
    pdf = to_pdf(report.to_html(report.experiment_data(session, experiment_id)))
    return Response(pdf, media_type="application/pdf", headers=_name(experiment_id, "pdf"))
