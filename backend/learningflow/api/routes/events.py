"""Server-Sent Events of a run; `Last-Event-ID` (or `?after=`) replays what a browser missed."""

from __future__ import annotations

import asyncio
import contextlib
import json
from typing import Annotated

from fastapi import APIRouter, Header, Request
from sse_starlette.sse import EventSourceResponse
from starlette.concurrency import run_in_threadpool

from learningflow import runs
from learningflow.api import feed
from learningflow.api.deps import SessionDep
from learningflow.store.models import RunState

router = APIRouter(tags=["events"])

TERMINAL = {RunState.done, RunState.failed, RunState.stopped}


@router.get("/api/runs/{run_id}/events", response_class=EventSourceResponse)
async def run_events(
    run_id: int,
    request: Request,
    session: SessionDep,
    after: int = 0,
    last_event_id: Annotated[str | None, Header()] = None,
) -> EventSourceResponse:
    runs.get_run(session, run_id)
    session.close()  # give the connection back: a stream lives for hours, the pool has a handful
    start = int(last_event_id) if last_event_id and last_event_id.isdigit() else after

    async def stream():
        last, shared = start, await feed.join(run_id)
        try:
            while not await request.is_disconnected():
                items = shared.after(last)
                if items is None:  # behind the shared buffer: replay from the table
                    items, state = await run_in_threadpool(feed.fetch, run_id, last)
                else:
                    state = shared.state
                if not items and state in TERMINAL:  # the shared buffer may lag a change just made (an
                    items, state = await run_in_threadpool(feed.fetch, run_id, last)  # evaluation): ask the table
                    if not items and state in TERMINAL:  # nothing more will come: end the stream
                        yield {"event": "end", "data": json.dumps({"state": state})}
                        return
                for item in items:
                    last = item.id
                    yield {"id": str(item.id), "event": item.kind, "data": item.data}
                if not items:
                    with contextlib.suppress(TimeoutError):
                        await asyncio.wait_for(shared.changed.wait(), timeout=15)
        finally:
            feed.leave(shared)

    return EventSourceResponse(stream(), ping=15)
