"""A failed planning round (the LLM's replies stayed invalid after the re-asks) is never a dead end, through the
live stack and the local OpenAI-compatible test server: a reviewer re-plans it (here with the rule-based
team), continues with the active reward, or writes the reward by hand; a run without a reviewer re-plans by
itself with backoff and pauses with the reason after LEARNINGFLOW_REPLAN_MAX_ROUNDS (3) failed rounds."""

from __future__ import annotations

from learningflow.cli.main import app
from typer.testing import CliRunner

from tests.agents.test_llm_team_live import _script, _settled, _start
from tests.support.openai_server import NO_CODE_BLOCK, TWO_CODE_BLOCKS, WRONG_SIGNATURE

FAILING = [NO_CODE_BLOCK, TWO_CODE_BLOCKS, WRONG_SIGNATURE]  # three invalid replies: the reward fails
ONE_STAGE = {"total_episodes": 2}  # approved, the run ends after its stage: no later round asks the test server


def _failed(stack, run_id: int) -> tuple[dict, dict]:
    run = _settled(stack, run_id)
    proposal = run["latest_proposal"]
    assert run["state"] == "awaiting_review" and proposal["status"] == "failed", run
    assert proposal["recoverable"] and not proposal["actionable"]
    return run, proposal


def test_a_failed_round_is_approved_with_the_active_reward_only_when_asked(agent_stack, server):
    server.enqueue(*_script(FAILING))
    run_id = _start(agent_stack, **ONE_STAGE)
    run, failed = _failed(agent_stack, run_id)
    plain = agent_stack.http.post(f"/api/proposals/{failed['id']}/approve", json={})
    assert plain.status_code == 422
    (error,) = plain.json()["detail"]  # shaped like FastAPI's 422s: the field, then what to do
    assert error["loc"] == ["body", "reward_code"] and "keep_active_reward: true" in error["msg"]

    kept = agent_stack.http.post(f"/api/proposals/{failed['id']}/approve", json={"keep_active_reward": True})
    assert kept.status_code == 200, kept.text
    (decision,) = agent_stack.run(run_id)["decisions"]
    assert decision["final_code"] == failed["base_reward_code"]  # the active reward trains the stage
    assert decision["final_cell"] == failed["curriculum_cell"] == "medium/normal"
    again = agent_stack.http.post(f"/api/proposals/{failed['id']}/approve", json={"keep_active_reward": True})
    assert again.status_code == 409  # decided once


def test_a_failed_round_is_replanned_by_another_team_and_audited(agent_stack, server):
    server.enqueue(*_script(FAILING))
    run_id = _start(agent_stack)
    _, failed = _failed(agent_stack, run_id)
    bad = agent_stack.http.post(f"/api/proposals/{failed['id']}/replan", json={"agent_team": "oracle"})
    assert bad.status_code == 422 and bad.json()["detail"][0]["loc"][-1] == "agent_team"
    replanned = agent_stack.http.post(f"/api/proposals/{failed['id']}/replan", json={"agent_team": "offline"})
    assert replanned.status_code == 200, replanned.text
    run = agent_stack.wait_for(
        lambda: (r := agent_stack.run(run_id))["latest_proposal"]["id"] != failed["id"] and r,
        what="the re-planned round",
    )
    assert run["agent_team"] == "offline" and "no LLM" in run["latest_proposal"]["team_label"]
    assert run["latest_proposal"]["status"] == "pending"
    (decision,) = run["decisions"]
    assert decision["action"] == "replan" and decision["comment"] == "agent team openai -> offline"
    stale = agent_stack.http.post(f"/api/proposals/{failed['id']}/replan", json={})
    assert stale.status_code == 409 and "moved on" in stale.json()["detail"]


def test_a_failed_round_takes_a_hand_written_reward_and_a_chosen_cell(agent_stack, server):
    server.enqueue(*_script(FAILING, curriculum=["nope"] * 3))  # the curriculum fails too: no cell
    run_id = _start(agent_stack, **ONE_STAGE)
    _, failed = _failed(agent_stack, run_id)
    assert failed["curriculum_cell"] == "" and failed["reward_code"] == ""
    code = failed["base_reward_code"].replace("success = 10.0", "success = 12.0")
    no_cell = agent_stack.http.post(f"/api/proposals/{failed['id']}/approve", json={"reward_code": code})
    assert no_cell.status_code == 422 and no_cell.json()["detail"][0]["loc"] == ["body", "curriculum_cell"]
    body = {"reward_code": code, "curriculum_cell": "low/normal"}
    assert agent_stack.http.post(f"/api/proposals/{failed['id']}/approve", json=body).status_code == 200
    (decision,) = agent_stack.run(run_id)["decisions"]
    assert decision["final_code"] == code and decision["final_cell"] == "low/normal"
    assert "reward written by the reviewer" in decision["changes"]


def test_an_auto_run_replans_with_backoff_then_pauses_with_the_reason(agent_stack, server):
    server.enqueue(*(_script(FAILING) * 3))  # three failed rounds in a row
    run_id = _start(agent_stack, approval_mode="auto", **ONE_STAGE)
    run = agent_stack.wait_state(run_id, "paused", timeout=120)
    assert "stayed invalid in 3 planning rounds in a row for stage 0" in run["error"]
    assert "LEARNINGFLOW_REPLAN_MAX_ROUNDS=3" in run["error"] and "write the reward by hand" in run["error"]
    proposals = agent_stack.http.get(f"/api/runs/{run_id}/proposals").json()
    assert [p["status"] for p in proposals] == ["failed"] * 3 and proposals[-1]["recoverable"]
    audit = agent_stack.http.get(f"/api/runs/{run_id}/audit").json()
    auto = [a for a in audit if a["action"] == "replan"]
    assert [a["actor"] for a in auto] == ["auto", "auto"]
    assert "re-planning in 0.2 s" in auto[0]["comment"] and "re-planning in 0.4 s" in auto[1]["comment"]
    # a person continues from the pause with the active reward
    body = {"keep_active_reward": True}
    assert agent_stack.http.post(f"/api/proposals/{proposals[-1]['id']}/approve", json=body).status_code == 200
    assert agent_stack.wait_state(run_id, "done")["episodes_done"] == 2


def test_the_remote_cli_lists_a_failed_round_and_replans_it(agent_stack, server):
    server.enqueue(*_script(FAILING))
    run_id = _start(agent_stack)
    _, failed = _failed(agent_stack, run_id)
    token = agent_stack.http.post("/api/auth/tokens", json={"name": "failed-rounds"}).raise_for_status().json()
    env = {"LEARNINGFLOW_URL": agent_stack.base_url, "LEARNINGFLOW_TOKEN": token["token"]}
    listed = CliRunner().invoke(app, ["remote", "pending", "--run", str(run_id)], env=env)
    assert listed.exit_code == 0 and str(failed["id"]) in listed.output and "failed: replan" in listed.output
    replanned = CliRunner().invoke(app, ["remote", "replan", str(failed["id"]), "--team", "offline"], env=env)
    assert replanned.exit_code == 0, replanned.output
    run = agent_stack.wait_for(
        lambda: (r := agent_stack.run(run_id))["latest_proposal"]["id"] != failed["id"] and r,
        what="the re-planned round",
    )
    assert run["agent_team"] == "offline" and run["latest_proposal"]["status"] == "pending"
