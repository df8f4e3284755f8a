"""One shared tail of a run's event log per server process: however many pages watch a run, the database
is read once per wake-up and each event is serialized once; a page that is behind replays from the table.
"""

from __future__ import annotations

import asyncio
import bisect
import json
from dataclasses import dataclass

from sqlmodel import Session, func, select
from starlette.concurrency import run_in_threadpool

from learningflow.api.live import EventWaiter
from learningflow.store.db import get_engine
from learningflow.store.models import Run, RunEvent, RunState

BUFFER = 5000  # events kept in memory per watched run
PAGE = 500  # events per database read


@dataclass(frozen=True)
class Item:
    id: int
    kind: str
    data: str  # the payload, serialized once for every subscriber


def fetch(run_id: int, after: int) -> tuple[list[Item], str]:
    """Events after `after` (one page) and the run's state, from the database."""
    with Session(get_engine()) as session:
        rows = session.exec(
            select(RunEvent).where(RunEvent.run_id == run_id, RunEvent.id > after).order_by(RunEvent.id).limit(PAGE)
        ).all()
        run = session.get(Run, run_id)
        items = [Item(r.id, r.kind, json.dumps(r.payload)) for r in rows]
        return items, run.state if run else RunState.failed


def _last_id(run_id: int) -> int:
    with Session(get_engine()) as session:
        return session.exec(select(func.max(RunEvent.id)).where(RunEvent.run_id == run_id)).one() or 0


class RunFeed:
    """Follows one run; `items` holds every event with id > `floor`, oldest first (ids ascending)."""

    def __init__(self, run_id: int, floor: int):
        self.run_id = run_id
        self.floor = floor
        self.items: list[Item] = []
        self.ids: list[int] = []
        self.state = RunState.planning
        self.users = 0
        self.closing = False
        self.changed = asyncio.Event()
        self._task: asyncio.Task | None = None

    @property
    def last(self) -> int:
        return self.ids[-1] if self.ids else self.floor

    def start(self) -> None:
        self._task = asyncio.create_task(self._follow())

    async def _follow(self) -> None:
        waiter = EventWaiter(self.run_id)
        try:
            await waiter.wait(timeout=0.01)  # subscribe before the first read, so no wake-up falls in between
            while self.users > 0:
                rows, self.state = await run_in_threadpool(fetch, self.run_id, self.last)
                self.items.extend(rows)
                self.ids.extend(r.id for r in rows)
                if len(self.items) > 2 * BUFFER:  # drop the older half at once (amortized)
                    self.floor = self.ids[-BUFFER - 1]
                    del self.items[:-BUFFER], self.ids[:-BUFFER]
                self.changed.set()  # wake every subscriber, then arm the next wake-up
                self.changed = asyncio.Event()
                if len(rows) < PAGE:
                    await waiter.wait()
            self.closing = True  # no await since the check: a new page cannot have joined in between
        finally:
            self.closing = True
            await waiter.close()
            if _feeds.get(self.run_id) is self:
                del _feeds[self.run_id]

    def after(self, last: int) -> list[Item] | None:
        """Buffered events after `last`, or None if the buffer no longer reaches back that far."""
        if last < self.floor:
            return None
        return self.items[bisect.bisect_right(self.ids, last) :]


_feeds: dict[int, RunFeed] = {}


async def join(run_id: int) -> RunFeed:
    feed = _feeds.get(run_id)
    if feed is None or feed.closing:
        feed = RunFeed(run_id, await run_in_threadpool(_last_id, run_id))
        if (other := _feeds.get(run_id)) is not None and not other.closing:  # joined meanwhile
            feed = other
        else:
            _feeds[run_id] = feed
            feed.start()
    feed.users += 1
    return feed


def leave(feed: RunFeed) -> None:
    feed.users -= 1  # the follower stops at its next wake-up once nobody is left
