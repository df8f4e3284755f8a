"""A reviewer steers the rule-based team ("no LLM") through the live stack: a cell asked for in a comment or
in the form becomes the next proposal's cell and is quoted; raise / keep move (or keep) the reward's weights;
a cell override trains the chosen cell and is an audited curriculum edit; bad steering is a 422, storing nothing."""

from __future__ import annotations

import re

import pytest

from tests.agents.test_offline_team_live import _next_proposal

BODY = {"scenario": "merging", "total_episodes": 4, "stage_episodes": 1, "reward_interval": 1}


def _first(stack, **overrides) -> tuple[int, dict]:
    run_id = stack.http.post("/api/runs", json={**BODY, **overrides}).raise_for_status().json()["id"]
    first = stack.wait_for(
        lambda: (p := stack.run(run_id)["latest_proposal"]) and p["status"] == "pending" and p,
        what="the first proposal",
    )
    return run_id, first


def _weight(code: str, name: str) -> float:
    (value,) = re.findall(rf"{name} = -?([0-9.]+)", code)
    return float(value)


@pytest.mark.parametrize(
    ("reject", "source"),
    [
        ({"comment": "Hold on empty/normal is fine, but I want low density next: please try low/normal"}, "comment"),
        ({"feedback": {"next_cell": "low/normal"}}, "form"),
    ],
)
def test_a_requested_cell_becomes_the_next_proposal_and_is_quoted(agent_stack, reject, source):
    run_id, first = _first(agent_stack)
    assert first["curriculum_cell"] == "empty/normal"
    agent_stack.http.post(f"/api/proposals/{first['id']}/reject", json=reject).raise_for_status()
    second = _next_proposal(agent_stack, run_id, first["id"])
    assert second["curriculum_cell"] == "low/normal"
    assert f"asked for low/normal in the {source}" in second["curriculum_rationale"]
    assert f"next cell low/normal, from the {source}" in second["curriculum_analysis"]
    assert "taken into account" not in second["curriculum_analysis"]
    if source == "comment":
        assert reject["comment"] in second["curriculum_rationale"]  # quoted verbatim


def test_free_text_without_a_cell_is_said_not_acted_on(agent_stack):
    run_id, first = _first(agent_stack)
    comment = "Drive more smoothly, please."
    agent_stack.http.post(f"/api/proposals/{first['id']}/reject", json={"comment": comment}).raise_for_status()
    second = _next_proposal(agent_stack, run_id, first["id"])
    assert "Not acted on (reviewer **" in second["curriculum_analysis"]
    assert f'the comment "{comment}" names no cell' in second["curriculum_analysis"]
    assert "free text is read only by an LLM team" in second["reward_analysis"]


def test_raise_moves_the_weight_up_and_keep_leaves_the_code_byte_identical(agent_stack):
    run_id, first = _first(agent_stack)
    collision = _weight(first["reward_code"], "collision")
    raised = {"feedback": {"components": {"collision": "raise"}}}
    agent_stack.http.post(f"/api/proposals/{first['id']}/reject", json=raised).raise_for_status()
    second = _next_proposal(agent_stack, run_id, first["id"])
    assert _weight(second["reward_code"], "collision") == pytest.approx(collision * 1.5)
    assert "-    collision = -10.0 if state.collided else 0.0" in second["diff"]
    assert "+    collision = -15.0 if state.collided else 0.0" in second["diff"]
    assert "Reviewer asked to raise collision: 10 -> 15." in second["reward_analysis"]
    assert "Acted on the feedback of reviewer" in second["reward_analysis"]

    # approve it: the next round's reward must stay as it is when every term is to be kept
    components = ("progress", "speed", "headway", "lane_change", "success", "collision", "timeout")
    keep = {"feedback": {"components": dict.fromkeys(components, "keep")}}
    agent_stack.http.post(f"/api/proposals/{second['id']}/approve", json=keep).raise_for_status()
    third = _next_proposal(agent_stack, run_id, second["id"])
    assert third["reward_code"] == second["reward_code"] == third["base_reward_code"]  # byte-identical
    assert third["diff"] == ""
    assert "Unchanged: the proposed reward is the active reward" in third["reward_analysis"]
    assert "raised" not in third["reward_analysis"]
    assert "Stage 0, correlation of each term with success (which terms track the task): " in third["reward_analysis"]


def test_a_cell_override_trains_the_chosen_cell_and_is_an_audited_curriculum_edit(agent_stack):
    run_id, first = _first(agent_stack, total_episodes=2)
    body = {"curriculum_cell": "low/normal", "eps": 0.0, "comment": "straight to low density"}
    agent_stack.http.post(f"/api/proposals/{first['id']}/approve", json=body).raise_for_status()
    second = _next_proposal(agent_stack, run_id, first["id"])
    episodes = agent_stack.http.get(f"/api/runs/{run_id}/episodes").raise_for_status().json()
    assert episodes and {e["cell"] for e in episodes if e["stage_index"] == 0} == {"low/normal"}  # eps 0: no picks
    (decision,) = agent_stack.run(run_id)["decisions"]
    assert (decision["action"], decision["proposed_cell"], decision["final_cell"]) == (
        "edit_approve",
        "empty/normal",
        "low/normal",
    )
    assert decision["eps"] == 0.0 and decision["final_code"] == first["reward_code"]  # the reward as proposed
    audit = agent_stack.http.get(f"/api/runs/{run_id}/audit").raise_for_status().json()
    assert "curriculum edited: empty/normal → low/normal" in next(a for a in audit if a["proposal_id"])["changes"]
    assert "over 1 episodes" in second["curriculum_analysis"] and "On **low/normal**" in second["curriculum_analysis"]
    calls = agent_stack.http.get(f"/api/runs/{run_id}/agent-calls").raise_for_status().json()
    prompt = agent_stack.http.get(f"/api/agent-calls/{calls[-1]['id']}").json()["prompt"]
    assert "trained low/normal instead of the proposed empty/normal" in prompt  # in the agents' memory


@pytest.mark.parametrize(
    ("body", "field", "words"),
    [
        ({"curriculum_cell": "moon/normal"}, "curriculum_cell", "valid cells: empty/defensive"),
        ({"eps": 1.5}, "eps", "less than or equal to 1"),
        ({"eps": -0.1}, "eps", "greater than or equal to 0"),
        ({"feedback": {"next_cell": "sideways"}}, "next_cell", "or easier / harder / same"),
        ({"feedback": {"components": {"collision": "double"}}}, "collision", "'raise', 'lower' or 'keep'"),
        ({"feedback": {"components": {"comfort": "raise"}}}, None, "unknown component(s) 'comfort'"),
        ({"reward_code": "def reward(state):\n    return 0.0, {}\n", "keep_active_reward": True}, None, "not both"),
    ],
)
def test_bad_steering_is_a_422_naming_the_field_and_stores_nothing(agent_stack, body, field, words):
    run_id, first = _first(agent_stack, total_episodes=1)
    response = agent_stack.http.post(f"/api/proposals/{first['id']}/approve", json=body)
    assert response.status_code == 422, response.text
    detail = response.json()["detail"]
    text = detail if isinstance(detail, str) else " ".join(e["msg"] for e in detail)
    assert words in text
    if field:
        assert detail[0]["loc"][-1] == field
    run = agent_stack.run(run_id)
    assert run["decisions"] == [] and run["state"] == "awaiting_review"
    assert run["latest_proposal"]["status"] == "pending"


def test_the_agents_rehearsal_trains_beside_their_cell_and_is_shown(agent_stack):
    run_id, first = _first(agent_stack, total_episodes=40, stage_episodes=20)
    assert first["curriculum_cell"] == "empty/normal" and first["rehearsal"]["share"] == 0.5
    assert set(first["rehearsal"]["cells"]) == {"empty/random", "low/random", "medium/random", "high/random"}
    page = agent_stack.http.get(f"/proposals/{first['id']}").text
    assert 'id="proposal-rehearsal"' in page and "Rehearsal: 50% of the episodes not picked by eps" in page
    agent_stack.http.post(f"/api/proposals/{first['id']}/approve", json={"eps": 0.0}).raise_for_status()
    second = _next_proposal(agent_stack, run_id, first["id"])
    # after a stage the rehearsal is weighted by what is left to learn, and the page shows each cell's part
    shares = second["rehearsal"]["weights"]
    assert len(shares) == len(second["rehearsal"]["cells"]) and len(set(shares)) > 1
    assert "% of them)" in agent_stack.http.get(f"/proposals/{second['id']}").text
    episodes = agent_stack.http.get(f"/api/runs/{run_id}/episodes").raise_for_status().json()
    played = {e["cell"] for e in episodes if e["stage_index"] == 0}
    # eps 0: every episode is the agents' cell or one of their rehearsal cells, and both occur
    assert (
        "empty/normal" in played
        and played - {"empty/normal"}
        and played <= {"empty/normal", *first["rehearsal"]["cells"]}
    )
