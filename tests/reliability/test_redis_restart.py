"""Redis (broker + live-event bus) restarted while a run trains: the web app keeps serving, the live
stream replays everything from the database, the worker reconnects and the run finishes."""

from __future__ import annotations

import time

import pytest
from learningflow.cli.local_processes import PrivateRedis

from tests.support.stack import running_stack
from tests.test_api_flow import _read_events

FAST_RECOVERY = {"LEARNINGFLOW_STAGE_LEASE_S": "3", "LEARNINGFLOW_PLAN_LEASE_S": "5"}


def test_redis_down_the_web_app_keeps_serving(tmp_path):
    """Short version: with the broker and event bus gone, reads, writes and live replay still work."""
    redis = PrivateRedis(tmp_path / "redis")
    redis.start()
    try:
        with running_stack(tmp_path / "stack", {"REDIS_URL": redis.url}, worker=False) as stack:
            first = stack.http.post("/api/runs", json={"name": "before", "total_episodes": 2, "stage_episodes": 2})
            redis.kill()
            assert stack.http.get("/health").status_code == 200
            created = stack.http.post("/api/runs", json={"name": "during", "total_episodes": 2, "stage_episodes": 2})
            assert created.status_code == 201  # stored; the recovery sweep queues its planning later
            assert stack.run(created.json()["id"])["state"] == "planning"
            events = _read_events(stack, first.json()["id"])  # the live page replays from the database
            assert [e["event"] for e in events][:1] == ["state"]
            redis.start()
            assert stack.http.get("/api/runs").status_code == 200
    finally:
        redis.kill()


@pytest.mark.slow
def test_redis_restart_while_training(tmp_path):
    redis = PrivateRedis(tmp_path / "redis")
    redis.start()
    try:
        env = {**FAST_RECOVERY, "REDIS_URL": redis.url}
        with running_stack(tmp_path / "stack", env) as stack:
            run = stack.http.post(
                "/api/runs",
                json={"name": "redis restart", "total_episodes": 24, "stage_episodes": 12, "approval_mode": "auto"},
            ).json()
            stack.wait_for(
                lambda: stack.http.get(f"/api/runs/{run['id']}/episodes").json(), interval=0.2, what="training"
            )
            redis.kill()
            down_since = time.monotonic()
            assert stack.http.get("/health").status_code == 200  # the web app keeps serving
            assert stack.http.get(f"/api/runs/{run['id']}").status_code == 200
            time.sleep(2)
            redis.start()  # empty: every queued message is gone; the worker's sweep requeues what is lost
            final = stack.wait_state(run["id"], "done", timeout=300)
            assert time.monotonic() - down_since < 300
            episodes = [e["index"] for e in stack.http.get(f"/api/runs/{run['id']}/episodes").json()]
            assert episodes == list(range(24)) and final["episodes_done"] == 24
            streamed = [
                ep["index"]
                for e in _read_events(stack, run["id"])
                if e["event"] == "episodes"
                for ep in e["data"]["episodes"]
            ]
            assert sorted(set(streamed)) == list(range(24))  # a reconnecting page replays every episode
    finally:
        redis.kill()
