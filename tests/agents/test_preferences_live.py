"""A reviewer's preferences between recorded episodes, through the live stack and the OpenAI test server:
two reward candidates' short-evaluation policies replayed, the preferred one becomes the proposed reward
(ahead of the automatic score), and the comparison is in the next round's prompts; bad ones are 422s."""

from __future__ import annotations

from tests.agents.test_llm_team_live import REWARD_CAUTIOUS, _calls, _script, _settled, _start
from tests.support.openai_server import REWARD_OK


def _replay(stack, run_id: int, **body) -> dict:
    response = stack.http.post(f"/api/runs/{run_id}/replays", json=body, timeout=120)
    assert response.status_code == 201, response.text
    return response.json()


def test_preferring_a_candidates_episode_ranks_it_first_and_reaches_the_next_prompts(agent_stack, server):
    server.enqueue(*_script([REWARD_OK, REWARD_CAUTIOUS]))
    body = {"reward_candidates": 2, "rank_episodes": 1, "total_episodes": 4, "stage_episodes": 2, "reward_interval": 2}
    run_id = _start(agent_stack, **body)
    proposal = _settled(agent_stack, run_id)["latest_proposal"]
    by_rank = sorted(proposal["candidates"], key=lambda c: c["rank"])
    assert all(c["evaluation"]["checkpoint"] for c in by_rank)  # each candidate's policy was kept
    first, second = by_rank
    played = {
        c["index"]: _replay(agent_stack, run_id, proposal_id=proposal["id"], candidate=c["index"]) for c in by_rank
    }
    assert played[second["index"]]["candidate"] == second["index"] and "candidate #" in played[second["index"]]["label"]

    body = {"better": played[second["index"]]["id"], "worse": played[first["index"]]["id"], "tags": ["smooth"]}
    stored = agent_stack.http.post(f"/api/runs/{run_id}/preferences", json={**body, "comment": "calmer"})
    assert stored.status_code == 201, stored.text
    assert stored.json()["better"]["id"] == body["better"] and stored.json()["actor"]
    reranked = agent_stack.http.get(f"/api/proposals/{proposal['id']}").json()
    assert reranked["reward_code"] == second["code"]  # the reviewer's choice, ahead of the automatic score
    ranks = {c["index"]: (c["rank"], c["votes"]) for c in reranked["candidates"]}
    assert ranks == {second["index"]: (1, 1), first["index"]: (2, -1)}
    listed = agent_stack.http.get(f"/api/runs/{run_id}/preferences").json()
    assert [(p["tags"], p["comment"]) for p in listed] == [(["smooth"], "calmer")]

    agent_stack.http.post(f"/api/proposals/{proposal['id']}/approve", json={}).raise_for_status()
    server.enqueue(*_script([REWARD_OK, REWARD_CAUTIOUS]))  # the next round reads the comparison
    nxt = agent_stack.wait_for(
        lambda: (
            (p := agent_stack.run(run_id)["latest_proposal"])["id"] != proposal["id"] and p["status"] == "pending" and p
        ),
        timeout=180,
        what="the next proposal",
    )
    prompts = {c["role"]: c["prompt"] for c in _calls(agent_stack, proposal_id=nxt["id"])}
    line = f"preferred reward candidate {second['index']} of the stage-0 round"
    assert line in prompts["curriculum_analysis"] and line in prompts["reward_analysis"]
    assert "(smooth): calmer" in prompts["reward_analysis"] and "smooth x1" in prompts["reward_analysis"]
    assert agent_stack.run(run_id)["decisions"][0]["final_code"] == second["code"]


def test_bad_preferences_are_422s_naming_the_field_and_store_nothing(agent_stack, server):
    server.enqueue(*_script([REWARD_OK]))
    run_id = _start(agent_stack, total_episodes=2)
    proposal = _settled(agent_stack, run_id)["latest_proposal"]
    agent_stack.http.post(f"/api/proposals/{proposal['id']}/approve", json={}).raise_for_status()
    agent_stack.wait_state(run_id, "done", timeout=180)
    a, b = (_replay(agent_stack, run_id, seed=s) for s in (1, 2))
    server.enqueue(*_script([REWARD_OK]))
    other_run = _start(agent_stack, total_episodes=2)
    _settled(agent_stack, other_run)
    cases = [
        ({"better": a["id"], "worse": a["id"]}, None, "two different replays"),
        ({"better": a["id"], "worse": 999_999}, "worse", "replay 999999 does not exist"),
        ({"better": a["id"], "worse": b["id"], "tags": ["x" * 41]}, "tags", "at most 40 characters"),
    ]
    for body, field, words in cases:
        response = agent_stack.http.post(f"/api/runs/{run_id}/preferences", json=body)
        assert response.status_code == 422, response.text
        assert words in str(response.json()["detail"])
        if field:
            assert field in response.json()["detail"][0]["loc"]
    foreign = agent_stack.http.post(f"/api/runs/{other_run}/preferences", json={"better": a["id"], "worse": b["id"]})
    assert foreign.status_code == 422 and f"is an episode of run {run_id}, not of run {other_run}" in foreign.text
    no_policy = agent_stack.http.post(
        f"/api/runs/{run_id}/replays", json={"proposal_id": proposal["id"], "candidate": 0}
    )
    assert no_policy.status_code == 422 and "no kept short-evaluation policy" in no_policy.text
    half = agent_stack.http.post(f"/api/runs/{run_id}/replays", json={"candidate": 0})
    assert half.status_code == 422 and "proposal_id and candidate together" in half.text
    assert agent_stack.http.get(f"/api/runs/{run_id}/preferences").json() == []
    assert agent_stack.http.get(f"/api/runs/{other_run}/preferences").json() == []
