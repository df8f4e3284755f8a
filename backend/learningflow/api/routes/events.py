"""Server-Sent Events of a run; `Last-Event-ID` (or `?after=`) replays what a browser missed."""

from __future__ import annotations

import json
from typing import Annotated

from fastapi import APIRouter, Header, Request
from sqlmodel import Session, select
from sse_starlette.sse import EventSourceResponse
from starlette.concurrency import run_in_threadpool

from learningflow import workflow
from learningflow.api.deps import SessionDep
from learningflow.api.live import EventWaiter
from learningflow.store.db import get_engine
from learningflow.store.models import Run, RunEvent, RunState

router = APIRouter(tags=["events"])

TERMINAL = {RunState.done, RunState.failed, RunState.stopped}


def _fetch(run_id: int, after: int) -> tuple[list[RunEvent], str]:
    with Session(get_engine()) as session:
        rows = session.exec(
            select(RunEvent).where(RunEvent.run_id == run_id, RunEvent.id > after).order_by(RunEvent.id).limit(500)
        ).all()
        run = session.get(Run, run_id)
        return list(rows), run.state if run else RunState.failed


@router.get("/api/runs/{run_id}/events", response_class=EventSourceResponse)
async def run_events(
    run_id: int,
    request: Request,
    session: SessionDep,
    after: int = 0,
    last_event_id: Annotated[str | None, Header()] = None,
) -> EventSourceResponse:
    workflow.get_run(session, run_id)
    start = int(last_event_id) if last_event_id and last_event_id.isdigit() else after

    async def stream():
        last, waiter = start, EventWaiter(run_id)
        try:
            while not await request.is_disconnected():
                rows, state = await run_in_threadpool(_fetch, run_id, last)
                for event in rows:
                    last = event.id
                    yield {"id": str(event.id), "event": event.kind, "data": json.dumps(event.payload)}
                if not rows:
                    if state in TERMINAL:  # nothing more will come: end the stream
                        yield {"event": "end", "data": json.dumps({"state": state})}
                        return
                    await waiter.wait()
        finally:
            await waiter.close()

    return EventSourceResponse(stream(), ping=15)
