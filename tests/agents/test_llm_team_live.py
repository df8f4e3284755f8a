"""The LLM agent team through a live stack: real worker and server, a real local OpenAI-compatible server.

The test server runs in this process and answers the worker's HTTP calls from a script, in the
order the planning round asks: curriculum analysis, curriculum generation (+ re-asks), reward
analysis, reward generation (+ re-asks).
"""

from __future__ import annotations

import pytest
import sqlalchemy as sa

from tests.agents.conftest import LLM_KEY, LLM_TIMEOUT_S
from tests.support.openai_server import (
    CODE_THAT_RAISES,
    CURRICULUM_JSON,
    NO_CODE_BLOCK,
    PLAIN_TEXT,
    REWARD_OK,
    TWO_CODE_BLOCKS,
    WRONG_SIGNATURE,
    completion,
    delayed,
    error,
    fenced_python,
    malformed_json,
)

REWARD_CAUTIOUS = fenced_python(
    """def reward(state):
    progress = 0.05 * state.progress
    headway = -0.1 if state.time_headway < 1.5 else 0.0
    collision = -20.0 if state.collided else 0.0
    success = 15.0 if state.success else 0.0
    components = {"progress": progress, "headway": headway, "collision": collision, "success": success}
    return sum(components.values()), components"""
)


def _start(stack, **overrides) -> int:
    body = {"scenario": "merging", "total_episodes": 4, "stage_episodes": 2, "agent_team": "openai", **overrides}
    return stack.http.post("/api/runs", json=body).raise_for_status().json()["id"]


def _settled(stack, run_id: int, *states: str) -> dict:
    return stack.wait_state(run_id, *(states or ("awaiting_review", "paused")), timeout=120)


def _user_prompt(server, i: int) -> str:
    return server.requests[i].body["messages"][-1]["content"]


def _calls(stack, **where) -> list[dict]:
    """Stored AgentCall rows (the API leaves the prompts out, the reviewer page reads them from here)."""
    engine = sa.create_engine(f"sqlite:///{stack.env['LEARNINGFLOW_DATA_DIR']}/learningflow.db")
    clause = " AND ".join(f"{k} = :{k}" for k in where)
    try:
        with engine.connect() as conn:
            rows = conn.execute(sa.text(f"SELECT * FROM agentcall WHERE {clause} ORDER BY id"), where)
            return [dict(r._mapping) for r in rows]
    finally:
        engine.dispose()


def _script(reward_replies: list[str], curriculum: list[str] = (CURRICULUM_JSON,)) -> list:
    return [
        completion(PLAIN_TEXT),
        *(completion(t) for t in curriculum),
        completion(PLAIN_TEXT),
        *(completion(t) for t in reward_replies),
    ]


def test_happy_path_llm_proposal_passes_decoding(agent_stack, server):
    server.enqueue(*_script([REWARD_OK]))
    run_id = _start(agent_stack)
    run = _settled(agent_stack, run_id)
    proposal = run["latest_proposal"]
    assert run["state"] == "awaiting_review" and proposal["status"] == "pending", run
    assert proposal["curriculum_cell"] == "medium/normal"
    assert "def reward(state):" in proposal["reward_code"] and "```" not in proposal["reward_code"]
    assert proposal["team_label"] == "LLM team (openai: test-model)"
    assert proposal["curriculum_analysis"] == PLAIN_TEXT == proposal["reward_analysis"]
    calls = _calls(agent_stack, proposal_id=proposal["id"])
    assert [c["role"] for c in calls] == [
        "curriculum_analysis",
        "curriculum_generation",
        "reward_analysis",
        "reward_generation",
    ]
    assert all(c["prompt_tokens"] == 42 and c["completion_tokens"] == 17 and c["model"] == "test-model" for c in calls)
    assert all(c["cost_usd"] == pytest.approx(42 / 1000 * 0.5 + 17 / 1000 * 1.5) for c in calls)  # price table
    assert all(c["latency_ms"] > 0 and c["response"] for c in calls)
    # system = the role statement, user = the rendered rest of the prompt
    first = server.requests[0].body["messages"]
    assert [m["role"] for m in first] == ["system", "user"]
    assert first[0]["content"].startswith("You are the curriculum analysis agent")
    assert calls[0]["prompt"].startswith(first[0]["content"]) and first[1]["content"] in calls[0]["prompt"]
    assert server.requests[0].headers["authorization"] == f"Bearer {LLM_KEY}"  # the key is used ...
    assert proposal["candidates"][0]["code"] == proposal["reward_code"]
    assert proposal["candidates"][0]["warnings"], "magnitude warnings of the dry run reach the reviewer"


def test_malformed_curriculum_json_is_reasked_with_the_error(agent_stack, server):
    server.enqueue(*_script([REWARD_OK], curriculum=['{"cell": "medium/normal", "rationale": ', CURRICULUM_JSON]))
    run = _settled(agent_stack, _start(agent_stack))
    assert run["latest_proposal"]["status"] == "pending"
    reask = _user_prompt(server, 2)
    assert "Your previous answer was rejected" in reask and "curriculum reply is not a JSON object" in reask
    assert "Your previous answer was rejected" not in _user_prompt(server, 1)


def test_reward_failures_are_reasked_then_the_proposal_fails_with_the_error(agent_stack, server):
    server.enqueue(*_script([NO_CODE_BLOCK, TWO_CODE_BLOCKS, WRONG_SIGNATURE]))
    run = _settled(agent_stack, _start(agent_stack))
    proposal = run["latest_proposal"]
    assert proposal["status"] == "failed" and proposal["reward_code"] == ""
    assert "the function must be named `reward`, found `compute_reward`" in proposal["error"]
    assert run["error"] == proposal["error"]  # the reviewer sees why
    assert "no ```python block found" in _user_prompt(server, 4)  # each re-ask carries the last error
    assert "found 2 ```python blocks" in _user_prompt(server, 5)
    errors = [c["error"] for c in _calls(agent_stack, proposal_id=proposal["id"]) if c["role"] == "reward_generation"]
    assert len(errors) == 3 and all(errors)


def test_code_that_raises_is_reasked_with_the_traceback_and_fixed(agent_stack, server):
    server.enqueue(*_script([CODE_THAT_RAISES, REWARD_OK]))
    run = _settled(agent_stack, _start(agent_stack))
    assert run["latest_proposal"]["status"] == "pending"
    assert "ZeroDivisionError" in _user_prompt(server, 4) and "line 2" in _user_prompt(server, 4)


def test_rate_limit_then_success(agent_stack, server):
    server.enqueue(error(429, retry_after=0), *_script([REWARD_OK]))
    run = _settled(agent_stack, _start(agent_stack))
    assert run["state"] == "awaiting_review" and run["latest_proposal"]["status"] == "pending"
    assert len(server.requests) == 5  # one retry, then the four calls


def test_timeouts_pause_the_run_and_resume_continues(agent_stack, server):
    slow = delayed(completion(PLAIN_TEXT), LLM_TIMEOUT_S * 3)
    server.enqueue(slow, slow)  # first attempt and its one retry
    run_id = _start(agent_stack)
    run = _settled(agent_stack, run_id, "paused")
    assert run["latest_proposal"] is None
    assert "curriculum analysis agent could not be reached" in run["error"] and "resume" in run["error"]
    failed = _calls(agent_stack, run_id=run_id)
    assert [(c["role"], c["proposal_id"]) for c in failed] == [("curriculum_analysis", None)]
    assert failed[0]["error"].startswith("timeout") and "You are the curriculum analysis agent" in failed[0]["prompt"]
    assert agent_stack.http.post("/api/runs/999999/resume").status_code == 404

    server.reset()
    server.enqueue(*_script([REWARD_OK]))
    assert agent_stack.http.post(f"/api/runs/{run_id}/resume").raise_for_status().json()["state"] == "planning"
    run = _settled(agent_stack, run_id)
    assert run["latest_proposal"]["status"] == "pending" and run["error"] == ""
    assert len(_calls(agent_stack, run_id=run_id)) == 5  # the failed call is kept next to the new round
    conflict = agent_stack.http.post(f"/api/runs/{run_id}/resume")
    assert conflict.status_code == 409 and "not paused" in conflict.json()["detail"]


def test_malformed_http_body_pauses_the_run(agent_stack, server):
    server.enqueue(malformed_json())
    run = _settled(agent_stack, _start(agent_stack), "paused")
    assert "answered with something unusable" in run["error"] and ".." not in run["error"]


def test_reviewer_rejection_reaches_the_next_prompts(agent_stack, server):
    server.enqueue(*_script([REWARD_OK]), *_script([REWARD_OK]))
    run_id = _start(agent_stack)
    first = _settled(agent_stack, run_id)["latest_proposal"]
    comment = "Keep the merge gap above two seconds; the last reward ignored headway entirely."
    agent_stack.http.post(f"/api/proposals/{first['id']}/reject", json={"comment": comment}).raise_for_status()
    second = agent_stack.wait_for(
        lambda: (p := agent_stack.run(run_id)["latest_proposal"]) and p["id"] != first["id"] and p,
        what="the re-planned proposal",
    )
    reviewer = agent_stack.run(run_id)["decisions"][0]["actor"]
    prompts = [c["prompt"] for c in _calls(agent_stack, proposal_id=second["id"])]
    assert len(prompts) == 4
    assert all(comment in p and f"- {reviewer} (reject, stage 0): {comment}" in p for p in prompts)
    assert all(comment in m["content"] for r in server.requests[4:] for m in r.body["messages"][-1:])


def test_k_reward_candidates_are_checked_and_ranked(agent_stack, server):
    server.enqueue(*_script([REWARD_OK, REWARD_CAUTIOUS]))
    run = _settled(agent_stack, _start(agent_stack, reward_candidates=2, rank_episodes=1))
    proposal = run["latest_proposal"]
    candidates = proposal["candidates"]
    assert proposal["status"] == "pending" and len(candidates) == 2
    assert sorted(c["rank"] for c in candidates) == [1, 2]
    assert all(c["evaluation"]["episodes"] == 1 and "score" in c["evaluation"] for c in candidates)
    best = next(c for c in candidates if c["rank"] == 1)
    assert proposal["reward_code"] == best["code"]
    worse = next(c for c in candidates if c["rank"] == 2)
    assert (best["evaluation"]["score"], -best["index"]) >= (worse["evaluation"]["score"], -worse["index"])


def test_replay_team_reruns_a_recorded_round(agent_stack, server):
    run = _settled(agent_stack, _start(agent_stack, agent_team="replay"))
    proposal = run["latest_proposal"]
    assert proposal["status"] == "pending" and proposal["team_label"] == "LLM team (replay: test-model)"
    assert proposal["curriculum_cell"] == "medium/normal" and "def reward(state):" in proposal["reward_code"]
    calls = _calls(agent_stack, proposal_id=proposal["id"])
    assert [c["provider"] for c in calls] == ["replay"] * 4 and calls[-1]["model"] == "recorded-model"
    assert all(c["prompt"].startswith("You are the") for c in calls)  # prompts rendered afresh, not replayed
    assert server.requests == []  # no HTTP call: the transcript answered


def test_the_api_key_never_reaches_the_database_or_logs(agent_stack, server):
    data_dir = agent_stack.env["LEARNINGFLOW_DATA_DIR"]
    from pathlib import Path

    files = [p for p in Path(data_dir).rglob("*") if p.is_file() and p.suffix != ".zip"]
    assert any(p.name == "learningflow.db" for p in files)
    leaked = [str(p) for p in files if LLM_KEY.encode() in p.read_bytes()]
    assert leaked == []
