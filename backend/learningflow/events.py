"""Live events: appended to the run_event table (the replay log) and announced on Redis if configured."""

from __future__ import annotations

import logging
from functools import lru_cache

from sqlmodel import Session

from learningflow.settings import get_settings
from learningflow.store.models import RunEvent

log = logging.getLogger(__name__)


def channel(run_id: int) -> str:
    return f"learningflow:run:{run_id}"


def record(session: Session, run_id: int, kind: str, payload: dict) -> RunEvent:
    """Append an event in the caller's transaction; it becomes visible with the data it describes."""
    event = RunEvent(run_id=run_id, kind=kind, payload=payload)
    session.add(event)
    return event


@lru_cache
def _redis(url: str):
    import redis

    return redis.Redis.from_url(url, socket_timeout=2, socket_connect_timeout=2)


def announce(run_id: int) -> None:
    """Wake up live pages after a commit; without Redis they poll the event table instead."""
    url = get_settings().redis_url
    if not url:
        return
    try:
        _redis(url).publish(channel(run_id), "1")
    except Exception as exc:  # Redis down: pages fall back to polling, nothing is lost
        log.warning("could not announce event for run %s: %s", run_id, exc)
