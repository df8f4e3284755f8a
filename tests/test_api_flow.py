"""The walking-skeleton flow through real HTTP: create, proposal, approve, live episodes, next proposal."""

from __future__ import annotations

import json

import httpx
import pytest

RUN = {"name": "api flow", "scenario": "merging", "total_episodes": 16, "stage_episodes": 8}


def _proposal(stack, run_id: int) -> dict:
    return stack.wait_for(
        lambda: (p := stack.run(run_id)["latest_proposal"]) and p["status"] == "pending" and p,
        what="a pending proposal",
    )


def _flow(stack) -> None:
    run = stack.http.post("/api/runs", json=RUN).raise_for_status().json()
    assert run["state"] == "planning"
    first = _proposal(stack, run["id"])
    assert first["team_label"] == "Rule-based team (no LLM)"
    assert first["curriculum_cell"] == "empty/normal"
    assert "def reward(state):" in first["reward_code"]
    assert first["curriculum_analysis"] and first["reward_analysis"]

    approved = stack.http.post(f"/api/proposals/{first['id']}/approve", json={}).raise_for_status().json()
    assert approved["stage_index"] == 0

    second = stack.wait_for(
        lambda: (p := stack.run(run["id"])["latest_proposal"]) and p["id"] != first["id"] and p,
        what="the next proposal",
    )
    assert second["stage_index"] == 1 and second["status"] == "pending"
    assert second["base_reward_code"] == first["reward_code"]  # diffed against the active reward
    episodes = stack.http.get(f"/api/runs/{run['id']}/episodes").json()
    assert [e["index"] for e in episodes] == list(range(8))
    assert all(e["outcome"] in {"success", "collision", "timeout"} for e in episodes)
    assert all(set(e["components"]) >= {"progress", "success", "collision"} for e in episodes)
    state = stack.run(run["id"])
    assert state["episodes_done"] == 8 and state["stages_done"] == 1
    assert [d["action"] for d in state["decisions"]] == ["approve"]

    # The SSE stream replays everything stored; Last-Event-ID resumes after a given event.
    events = _read_events(stack, run["id"], after=0)
    kinds = [e["event"] for e in events]
    assert {"state", "proposal", "decision", "episodes"} <= set(kinds)
    streamed = [ep["index"] for e in events if e["event"] == "episodes" for ep in e["data"]["episodes"]]
    assert streamed == list(range(8))
    middle = events[len(events) // 2]["id"]
    resumed = _read_events(stack, run["id"], last_event_id=middle)
    assert [e["id"] for e in resumed] == [e["id"] for e in events if e["id"] > middle][: len(resumed)]


def _read_events(stack, run_id: int, after: int = 0, last_event_id: int | None = None) -> list[dict]:
    """Read the event stream until it has no more stored events (stops on a short idle)."""
    headers = {"Last-Event-ID": str(last_event_id)} if last_event_id is not None else {}
    headers.update(stack.auth_headers)
    events, current = [], {}
    try:
        with httpx.stream(
            "GET",
            f"{stack.base_url}/api/runs/{run_id}/events?after={after}",
            headers=headers,
            timeout=httpx.Timeout(10, read=3),
        ) as response:
            for line in response.iter_lines():
                if line.startswith("id:"):
                    current["id"] = int(line[3:].strip())
                elif line.startswith("event:"):
                    current["event"] = line[6:].strip()
                elif line.startswith("data:"):
                    current["data"] = json.loads(line[5:].strip())
                elif line == "" and current:
                    events.append(current)
                    current = {}
    except httpx.ReadTimeout:
        pass  # the run is still live: the stream stays open; we have everything stored
    return events


def test_flow_embedded_sqlite(sqlite_stack):
    _flow(sqlite_stack)


@pytest.mark.postgres
def test_flow_postgres_redis(postgres_redis_stack):
    _flow(postgres_redis_stack)
