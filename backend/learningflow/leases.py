"""Leases: a worker claims a stage and renews a heartbeat while it trains (a planning round renews its
run's the same way), and a sweep finds work whose worker is gone (SIGKILL, lost machine) and queues it again.

Brokers alone cannot do this: the filesystem transport forgets a consumed message, and Redis gives an
un-acked one back only after its visibility timeout (hours). A claim is a compare-and-set, so a
duplicate message never trains the same stage twice at once.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable
from datetime import timedelta

from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict
from sqlalchemy import and_, or_, update
from sqlmodel import Session, col, select

from learningflow.store.db import session_scope
from learningflow.store.models import Run, RunState, Stage, StageState, utcnow

log = logging.getLogger(__name__)


class LeaseSettings(BaseSettings):
    """How long a silent worker keeps its stage (LEARNINGFLOW_STAGE_LEASE_S) and planning round."""

    model_config = SettingsConfigDict(env_prefix="LEARNINGFLOW_", extra="ignore")

    stage_lease_s: float = Field(default=60.0, gt=0)  # s without a heartbeat before a stage is rerun
    plan_lease_s: float = Field(default=300.0, gt=0)  # s of a silent planning round or queued stage, then re-queue
    stage_max_attempts: int = Field(default=5, ge=1)  # workers a stage may lose before its run fails (a poison stage)


def lease_settings() -> LeaseSettings:
    return LeaseSettings()


def claim_stage(session: Session, stage_id: int) -> bool:
    """Take a queued stage, or a running one whose heartbeat is stale; False if someone holds it."""
    now = utcnow()
    stale = now - timedelta(seconds=lease_settings().stage_lease_s)
    claimed = session.exec(
        update(Stage)
        .where(
            col(Stage.id) == stage_id,
            or_(
                col(Stage.state) == StageState.queued,
                and_(
                    col(Stage.state) == StageState.running,
                    or_(col(Stage.heartbeat_at).is_(None), col(Stage.heartbeat_at) < stale),
                ),
            ),
        )
        .values(state=StageState.running, heartbeat_at=now, attempts=col(Stage.attempts) + 1)
    )
    return claimed.rowcount == 1


def release(stage_id: int) -> None:
    """Give a stage up at once (its heartbeat cleared) so a retry can claim it; best effort."""
    try:
        with session_scope() as session:
            session.exec(update(Stage).where(col(Stage.id) == stage_id).values(heartbeat_at=None))
    except Exception as exc:  # still unreachable: the lease simply runs out
        log.warning("could not release stage %s: %s", stage_id, exc)


class Heartbeat:
    """Renew a row's liveness timestamp from a background thread while the block runs: a training stage's
    `heartbeat_at`, or a planning run's `updated_at` (a long LLM round is then not taken for a lost one)."""

    def __init__(self, table, row_id: int, column: str, interval_s: float):
        self.table, self.row_id, self.column, self.interval_s = table, row_id, column, interval_s
        self._stop = threading.Event()
        name = f"heartbeat-{table.__tablename__}-{row_id}"
        self._thread = threading.Thread(target=self._beat, name=name, daemon=True)

    @classmethod
    def stage(cls, stage_id: int) -> Heartbeat:
        """A training stage's heartbeat, four beats per stage lease."""
        return cls(Stage, stage_id, "heartbeat_at", lease_settings().stage_lease_s / 4)

    @classmethod
    def planning(cls, run_id: int) -> Heartbeat:
        """A planning round's heartbeat on its run, four beats per planning lease."""
        return cls(Run, run_id, "updated_at", lease_settings().plan_lease_s / 4)

    def _touch(self) -> None:
        try:
            with session_scope() as session:
                row = col(self.table.id) == self.row_id
                session.exec(update(self.table).where(row).values({self.column: utcnow()}))
        except Exception as exc:  # database briefly away: try again next beat
            log.warning("heartbeat of %s %s failed: %s", self.table.__tablename__, self.row_id, exc)

    def _beat(self) -> None:
        while not self._stop.wait(self.interval_s):
            self._touch()

    def __enter__(self) -> Heartbeat:
        self._touch()  # at once: time spent queued before the work started must not count against the lease
        self._thread.start()
        return self

    def __exit__(self, *_exc) -> None:
        self._stop.set()
        self._thread.join(timeout=5)


def recover_stalled(dispatcher) -> list[tuple[str, int, int]]:
    """Queue again every stage whose worker went silent and every planning round that did; returns what."""
    settings = lease_settings()
    now = utcnow()
    stage_stale = now - timedelta(seconds=settings.stage_lease_s)
    plan_stale = now - timedelta(seconds=settings.plan_lease_s)
    with session_scope() as session:
        stages = session.exec(
            select(Stage.run_id, Stage.index)
            .join(Run, col(Run.id) == col(Stage.run_id))
            .where(
                col(Run.state) == RunState.training,
                or_(  # a lost train message is rare (queued); a lost worker is not (running)
                    and_(col(Stage.state) == StageState.queued, col(Stage.heartbeat_at) < plan_stale),
                    and_(
                        col(Stage.state) == StageState.running,
                        or_(col(Stage.heartbeat_at).is_(None), col(Stage.heartbeat_at) < stage_stale),
                    ),
                ),
            )
        ).all()
        planning = session.exec(
            select(Run.id).where(col(Run.state) == RunState.planning, col(Run.updated_at) < plan_stale)
        ).all()
    redone = []
    for run_id, index in stages:
        log.warning("stage %s of run %s has no live worker; queueing it again", index, run_id)
        dispatcher.train(run_id, index)
        redone.append(("train", run_id, index))
    for run_id in planning:
        log.warning("run %s has been planning since before %s; queueing a planning round", run_id, plan_stale)
        dispatcher.plan(run_id)
        redone.append(("plan", run_id, -1))
    return redone


class Sweeper:
    """Run `recover_stalled` now and then every half lease, in a daemon thread of the worker."""

    def __init__(self, dispatcher, interval_s: float | None = None, also: tuple[Callable[[], object], ...] = ()):
        self.dispatcher = dispatcher
        self.also = also  # more recovery of the layers above, e.g. experiment runs left unevaluated
        self.interval_s = interval_s or lease_settings().stage_lease_s / 2
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, name="stage-sweeper", daemon=True)

    def _loop(self) -> None:
        while True:
            try:
                recover_stalled(self.dispatcher)
                for recover in self.also:
                    recover()
            except Exception as exc:  # database or broker briefly away: the next sweep tries again
                log.warning("recovery sweep failed: %s", exc)
            if self._stop.wait(self.interval_s):
                return

    def start(self) -> Sweeper:
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
