"""The S/C/TO matrix of a run fanned out as one Celery task per cell, through the real worker."""

from __future__ import annotations

import pytest


def _trained_run(stack) -> int:
    run = stack.http.post(
        "/api/runs", json={"name": "eval", "total_episodes": 3, "stage_episodes": 3, "approval_mode": "auto"}
    ).json()
    stack.wait_state(run["id"], "done")
    return run["id"]


def _evaluate(stack) -> None:
    run_id = _trained_run(stack)
    started = stack.http.post(
        f"/api/runs/{run_id}/evaluations", json={"episodes_per_cell": 2, "scenarios": ["merging"]}
    )
    assert started.status_code == 202, started.text
    assert started.json()["cells"] == 4
    rows = stack.wait_for(
        lambda: stack.http.get(f"/api/runs/{run_id}/evaluations").json(), timeout=240, what="stored evaluation"
    )
    cells = rows[0]["cells"]
    assert sorted(c["density"] for c in cells) == ["empty", "high", "low", "medium"]
    for cell in cells:
        assert cell["episodes"] == 2 and cell["success"] + cell["collision"] + cell["timeout"] == 2
    assert stack.wait_state(run_id, "done")["error"] == ""  # back where it was


def test_fan_out_embedded(sqlite_stack):
    _evaluate(sqlite_stack)


@pytest.mark.postgres
def test_fan_out_redis_postgres(postgres_redis_stack):
    _evaluate(postgres_redis_stack)


def test_evaluation_requests_that_cannot_run_are_refused(sqlite_stack):
    stack = sqlite_stack
    run = stack.http.post("/api/runs", json={"total_episodes": 3, "stage_episodes": 3}).json()
    stack.wait_state(run["id"], "awaiting_review")
    no_checkpoint = stack.http.post(f"/api/runs/{run['id']}/evaluations", json={"episodes_per_cell": 1})
    assert no_checkpoint.status_code == 400 and "no checkpoint" in no_checkpoint.json()["detail"]
    assert stack.http.post(f"/api/runs/{run['id']}/evaluations", json={"episodes_per_cell": 0}).status_code == 422
    unknown = stack.http.post(f"/api/runs/{run['id']}/evaluations", json={"scenarios": ["moon"]})
    assert unknown.status_code == 400 and "valid scenarios" in unknown.json()["detail"]
    assert stack.run(run["id"])["state"] == "awaiting_review"  # nothing changed
