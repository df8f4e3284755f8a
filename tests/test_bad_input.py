"""Bad input gets a clear 422/404/409 naming the problem, and nothing stored changes."""

from __future__ import annotations

import pytest


@pytest.fixture(scope="module")
def stack(sqlite_stack):
    return sqlite_stack


def _snapshot(stack, run_id):
    run = stack.run(run_id)
    return run["state"], run["latest_proposal"]["status"], len(run["decisions"]), run["episodes_done"]


@pytest.mark.parametrize(
    ("payload", "field"),
    [
        ({"scenario": "moon"}, "scenario"),
        ({"total_episodes": 0}, "total_episodes"),
        ({"total_episodes": "many"}, "total_episodes"),
        ({"approval_mode": "sometimes"}, "approval_mode"),
        ({"colour": "red"}, "colour"),
        ({"total_episodes": 5, "stage_episodes": 10}, "stage_episodes"),
    ],
)
def test_invalid_run_payload_is_422_naming_the_field(stack, payload, field):
    before = stack.http.get("/api/runs").json()
    response = stack.http.post("/api/runs", json=payload)
    assert response.status_code == 422
    assert field in response.text
    assert stack.http.get("/api/runs").json() == before


def test_invalid_run_form_is_422_naming_the_field(stack):
    before = stack.http.get("/api/runs").json()
    response = stack.http.post("/runs", data={"scenario": "merging", "total_episodes": "-3", "stage_episodes": "2"})
    assert response.status_code == 422
    assert 'data-field="total_episodes"' in response.text
    assert "greater than or equal to 1" in response.text
    assert stack.http.get("/api/runs").json() == before


def test_double_approve_is_409_and_changes_nothing(stack):
    run = stack.http.post("/api/runs", json={"total_episodes": 4, "stage_episodes": 4}).json()
    proposal = stack.wait_for(lambda: stack.run(run["id"])["latest_proposal"], what="proposal")
    assert stack.http.post(f"/api/proposals/{proposal['id']}/approve", json={}).status_code == 200
    before = _snapshot(stack, run["id"])
    second = stack.http.post(f"/api/proposals/{proposal['id']}/approve", json={})
    assert second.status_code == 409
    assert "not pending" in second.json()["detail"]
    rejected = stack.http.post(f"/api/proposals/{proposal['id']}/reject", json={"comment": "too late"})
    assert rejected.status_code == 409
    after = _snapshot(stack, run["id"])
    assert after[2] == before[2]  # no extra decision stored
    stack.wait_state(run["id"], "done")


def test_reject_needs_a_comment_and_unknown_ids_are_404(stack):
    run = stack.http.post("/api/runs", json={"total_episodes": 4, "stage_episodes": 4}).json()
    proposal = stack.wait_for(lambda: stack.run(run["id"])["latest_proposal"], what="proposal")
    before = _snapshot(stack, run["id"])
    blank = stack.http.post(f"/api/proposals/{proposal['id']}/reject", json={"comment": "   "})
    assert blank.status_code == 422 and "comment" in blank.text
    assert stack.http.post(f"/api/proposals/{proposal['id']}/approve", json={"reward_code": 3}).status_code == 422
    assert stack.http.post("/api/proposals/999999/approve", json={}).status_code == 404
    assert stack.http.get("/api/runs/999999").status_code == 404
    assert _snapshot(stack, run["id"]) == before


def test_edited_code_that_does_not_compile_is_rejected_with_the_reason(stack):
    run = stack.http.post("/api/runs", json={"total_episodes": 4, "stage_episodes": 4}).json()
    proposal = stack.wait_for(lambda: stack.run(run["id"])["latest_proposal"], what="proposal")
    before = _snapshot(stack, run["id"])
    response = stack.http.post(
        f"/api/proposals/{proposal['id']}/approve", json={"reward_code": "def reward(state):\n    return (\n"}
    )
    assert response.status_code == 422
    assert "edited reward code is rejected" in response.json()["detail"]
    assert response.json()["errors"][0]["line"] == 2  # the line the editor marks
    assert _snapshot(stack, run["id"]) == before


def test_run_form_starts_any_method_preset_and_names_a_bad_one(stack):
    before = stack.http.get("/api/runs").json()
    bad = stack.http.post("/runs", data={"method": "magic", "total_episodes": "4", "stage_episodes": "2"})
    assert bad.status_code == 422 and 'data-field="method"' in bad.text and "valid methods" in bad.text
    assert stack.http.get("/api/runs").json() == before
    page = stack.http.get("/").text
    assert 'value="autoreward_iter5"' in page and 'value="dqn"' in page  # the form offers every preset
    created = stack.http.post(
        "/runs", data={"method": "vanilla", "algorithm": "a2c", "total_episodes": "2", "stage_episodes": "2"}
    )
    assert created.status_code in (200, 303)
    run = stack.http.get("/api/runs").json()[0]
    assert (run["method"], run["algorithm"]) == ("vanilla", "a2c")
    stack.wait_state(run["id"], "done")


def test_run_form_sets_the_reward_interval_and_eps_schedule_and_names_a_bad_one(stack):
    before = stack.http.get("/api/runs").json()
    form = {"total_episodes": "4", "stage_episodes": "2", "reward_interval": "4", "eps_schedule.start": "0.1"}
    bad = stack.http.post("/runs", data={**form, "eps_schedule.floor": "0.2"})
    assert bad.status_code == 422 and "must not exceed eps start" in bad.text
    assert 'name="eps_schedule.floor" value="0.2"' in bad.text  # the form keeps what was typed
    assert "eps schedule: " in bad.text and "eps_schedule: " not in bad.text  # named as the form names it
    zero = stack.http.post("/runs", data={**form, "reward_interval": "0"})
    assert zero.status_code == 422 and 'data-field="reward_interval"' in zero.text
    assert stack.http.get("/api/runs").json() == before
    created = stack.http.post("/runs", data={**form, "eps_schedule.decay": "0.5", "eps_schedule.floor": "0.02"})
    assert created.status_code in (200, 303)
    run = stack.http.get("/api/runs").json()[0]
    assert run["reward_interval"] == 4
    assert run["eps_schedule"] == {"start": 0.1, "decay": 0.5, "floor": 0.02}
    page = stack.http.get(f"/runs/{run['id']}").text
    assert "reward every 4 episodes" in page and "max(0.02, 0.1 × 0.5<sup>stage</sup>)" in page
    stack.http.post(f"/api/runs/{run['id']}/control", json={"action": "stop"})
