"""The offline rule-based team ("no LLM") through the live embedded stack: whole runs and reviewer edits."""

from __future__ import annotations

import re

import pytest
import sqlalchemy as sa


def _calls(stack, proposal_id: int) -> list[dict]:
    engine = sa.create_engine(f"sqlite:///{stack.env['LEARNINGFLOW_DATA_DIR']}/learningflow.db")
    try:
        with engine.connect() as conn:
            rows = conn.execute(
                sa.text("SELECT * FROM agentcall WHERE proposal_id = :p ORDER BY id"), {"p": proposal_id}
            )
            return [dict(r._mapping) for r in rows]
    finally:
        engine.dispose()


def _next_proposal(stack, run_id: int, after_id: int) -> dict:
    return stack.wait_for(
        lambda: (p := stack.run(run_id)["latest_proposal"]) and p["id"] != after_id and p,
        what="the next proposal",
    )


@pytest.mark.parametrize("scenario", ["merging", "overtaking"])
def test_offline_team_drives_a_whole_run(agent_stack, scenario):
    body = {"scenario": scenario, "total_episodes": 2, "stage_episodes": 1, "approval_mode": "auto"}
    body["reward_interval"] = 1  # a reward round every stage
    run_id = agent_stack.http.post("/api/runs", json=body).raise_for_status().json()["id"]
    run = agent_stack.wait_state(run_id, "done", "failed", "paused", timeout=240)
    assert run["state"] == "done", run
    assert run["episodes_done"] == 2 and run["stages_done"] == 2
    proposals = agent_stack.http.get(f"/api/runs/{run_id}/proposals").raise_for_status().json()
    assert [p["status"] for p in proposals] == ["approved", "approved"]
    assert all("no LLM" in p["team_label"] for p in proposals)
    assert all(f"{scenario.capitalize()} reward" in p["reward_code"] for p in proposals)
    first, second = proposals
    assert first["curriculum_cell"] == "empty/normal"
    assert "No training yet" in first["curriculum_analysis"]
    assert "over 1 episodes" in second["curriculum_analysis"]  # the second round read the first stage
    calls = _calls(agent_stack, second["id"])
    assert [c["role"] for c in calls] == [
        "curriculum_analysis",
        "curriculum_generation",
        "reward_analysis",
        "reward_generation",
    ]
    assert all(c["provider"] == "offline" and c["error"] == "" for c in calls)
    assert "stage 0: empty/normal ->" in calls[0]["prompt"]  # the reflector's curriculum history
    assert "Fine: each reward component per episode" in calls[2]["prompt"]
    assert "Reward code history R_hist (1 version(s)" in calls[3]["prompt"]


def test_reviewer_edit_and_rejection_reach_the_next_round(agent_stack):
    body = {"scenario": "merging", "total_episodes": 2, "stage_episodes": 1, "reward_interval": 1}
    run_id = agent_stack.http.post("/api/runs", json=body).raise_for_status().json()["id"]
    first = agent_stack.wait_for(
        lambda: (p := agent_stack.run(run_id)["latest_proposal"]) and p["status"] == "pending" and p,
        what="the first proposal",
    )
    edited, n = re.subn(r"success = [0-9.]+ if", "success = 123.5 if", first["reward_code"])
    assert n == 1
    comment = "Success must outweigh the headway penalties more clearly."
    agent_stack.http.post(
        f"/api/proposals/{first['id']}/approve", json={"reward_code": edited, "comment": comment}
    ).raise_for_status()
    second = _next_proposal(agent_stack, run_id, first["id"])
    reviewer = agent_stack.run(run_id)["decisions"][0]["actor"]

    prompts = {c["role"]: c["prompt"] for c in _calls(agent_stack, second["id"])}
    for prompt in prompts.values():
        assert f"- {reviewer} (edit_approve, edited the code, stage 0): {comment}" in prompt
        assert "+    success = 123.5 if state.success else 0.0" in prompt  # the edit itself, as a diff
    assert f"written by reviewer {reviewer}" in prompts["reward_generation"]  # R_hist attributes the edit
    assert second["reward_code"].strip() == edited.strip()  # the rule-based team keeps a person's edit
    assert f"edited by reviewer {reviewer}" in second["reward_analysis"]

    rejection = "Stay on empty roads one more stage."
    agent_stack.http.post(f"/api/proposals/{second['id']}/reject", json={"comment": rejection}).raise_for_status()
    third = _next_proposal(agent_stack, run_id, second["id"])
    prompts = [c["prompt"] for c in _calls(agent_stack, third["id"])]
    assert prompts and all(f"- {reviewer} (reject, stage 1): {rejection}" in p for p in prompts)
    assert rejection in third["curriculum_analysis"]  # the rule-based analysis quotes it too
