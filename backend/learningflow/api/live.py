"""Wait for new run events: a Redis pub/sub wake-up when configured, else a short poll."""

from __future__ import annotations

import asyncio
import contextlib

from learningflow.events import channel
from learningflow.settings import get_settings


class EventWaiter:
    """`await wait()` returns when an event may have arrived (or after a poll interval)."""

    def __init__(self, run_id: int):
        self.settings = get_settings()
        self.run_id = run_id
        self._pubsub = None

    async def _subscribe(self) -> None:
        import redis.asyncio as aioredis

        client = aioredis.Redis.from_url(self.settings.redis_url, socket_connect_timeout=2)
        pubsub = client.pubsub(ignore_subscribe_messages=True)
        await pubsub.subscribe(channel(self.run_id))
        self._pubsub = pubsub

    async def wait(self, timeout: float = 5.0) -> None:
        if self.settings.redis_url:
            try:
                if self._pubsub is None:
                    await self._subscribe()
                await self._pubsub.get_message(timeout=min(timeout, 2.0))
                return
            except Exception:  # Redis away: fall back to polling; the event table has everything
                self._pubsub = None
        await asyncio.sleep(self.settings.sse_poll_s)

    async def close(self) -> None:
        if self._pubsub is not None:
            with contextlib.suppress(Exception):
                await self._pubsub.aclose()
