"""A real Celery worker SIGKILLed in the middle of a stage: the stage reruns from the last checkpoint
once a worker is back, and the stored episodes have no duplicates and no holes."""

from __future__ import annotations

import json
import os
import signal

import pytest
import sqlalchemy as sa
from learningflow.cli.local_processes import PrivateRedis, stop_processes

from tests.reliability.processes import start_worker
from tests.support.stack import running_stack

LEASE = {"LEARNINGFLOW_STAGE_LEASE_S": "3"}  # s: a silent worker loses its stage quickly in tests


def _episodes(stack, run_id: int) -> list[int]:
    return [e["index"] for e in stack.http.get(f"/api/runs/{run_id}/episodes").json()]


def _query(stack, sql: str, **params) -> list[tuple]:
    url = stack.env.get("DATABASE_URL") or f"sqlite:///{stack.env['LEARNINGFLOW_DATA_DIR']}/learningflow.db"
    engine = sa.create_engine(url)
    with engine.connect() as conn:
        rows = conn.execute(sa.text(sql), params).all()
    engine.dispose()
    return [tuple(r) for r in rows]


def _stage_attempts(stack, run_id: int) -> list[tuple[int, str, int]]:
    return _query(stack, 'SELECT "index", state, attempts FROM stage WHERE run_id = :r ORDER BY "index"', r=run_id)


def kill_mid_stage_and_recover(stack, episodes: int = 16) -> None:
    worker = start_worker(stack, "worker-1")
    try:
        run = stack.http.post(
            "/api/runs", json={"name": "crash", "total_episodes": episodes * 2, "stage_episodes": episodes}
        ).json()
        proposal = stack.wait_for(
            lambda: (p := stack.run(run["id"])["latest_proposal"]) and p["status"] == "pending" and p,
            what="a proposal",
        )
        stack.http.post(f"/api/proposals/{proposal['id']}/approve", json={}).raise_for_status()
        stack.wait_for(lambda: _episodes(stack, run["id"]), interval=0.1, what="the first stored episodes")
        os.kill(worker.pid, signal.SIGKILL)
        worker.wait()
        partial = _episodes(stack, run["id"])
        assert 0 < len(partial) < episodes, "the kill must land in the middle of the stage"
        assert stack.run(run["id"])["state"] == "training"

        worker = start_worker(stack, "worker-2")
        stack.wait_for(
            lambda: (r := stack.run(run["id"]))["stages_done"] == 1 and r["state"] != "training",
            timeout=240,
            what="the stage to rerun and finish",
        )
        assert _episodes(stack, run["id"]) == list(range(episodes))  # no duplicates, no holes
        assert _stage_attempts(stack, run["id"]) == [(0, "done", 2)]
        # Live pages saw the lost attempt's episodes streamed: one rewind event tells them to reload the curves.
        rewinds = _query(stack, "SELECT payload FROM runevent WHERE run_id = :r AND kind = 'rewind'", r=run["id"])
        assert [json.loads(p) if isinstance(p, str) else p for (p,) in rewinds] == [
            {"stage_index": 0, "first_episode": 0}
        ]
        state = stack.run(run["id"])
        assert state["episodes_done"] == episodes and state["state"] in {"awaiting_review", "planning"}
    finally:
        stop_processes([worker])


def test_sigkill_mid_stage_with_the_filesystem_broker(tmp_path):
    with running_stack(tmp_path / "fs", LEASE, worker=False) as stack:
        kill_mid_stage_and_recover(stack)


@pytest.mark.slow
def test_sigkill_mid_stage_with_redis(tmp_path):
    redis = PrivateRedis(tmp_path / "redis")
    redis.start()
    try:
        with running_stack(tmp_path / "redis-stack", {**LEASE, "REDIS_URL": redis.url}, worker=False) as stack:
            kill_mid_stage_and_recover(stack)
    finally:
        redis.kill()
