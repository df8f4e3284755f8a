"""JSON bodies no strict encoder can echo (NaN, Infinity, 1e400, lone surrogates), in any field of every JSON
route that takes a body, over real HTTP: always a 4xx with a strict-JSON answer naming the field, never a
500, and nothing stored changes."""

from __future__ import annotations

import json

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

# Raw JSON tokens Python's json module reads (so FastAPI does) but cannot write back as strict JSON.
HOSTILE = ["NaN", "Infinity", "-Infinity", "1e400", "-1e400", '"\\ud800"', '"a\\udfffb"', '{"k\\ud83d": 1}']
FIELDS = {
    "/api/runs": ["name", "total_episodes", "stage_episodes", "seed", "reward_interval", "scenario", "eps_schedule"],
    "/api/auth/tokens": ["name"],
    "/api/users": ["username", "password", "role"],
    "/api/users/{user}": ["password", "role"],
    "/api/proposals/{proposal}/approve": ["comment", "reward_code"],
    "/api/proposals/{proposal}/reject": ["comment"],
    "/api/proposals/{proposal}/validate": ["reward_code"],
    "/api/runs/{run}/control": ["action"],
    "/api/runs/{run}/approval-mode": ["approval_mode"],
    "/api/runs/{run}/evaluations": ["episodes_per_cell", "scenarios"],
    "/api/runs/{run}/replays": ["stage_index", "seed"],
}
METHOD = {"/api/users/{user}": "PATCH", "/api/runs/{run}/approval-mode": "PUT"}


def _body(fields: dict[str, str]) -> bytes:
    """A JSON object whose values are raw tokens (json.dumps would refuse some, or write them differently)."""
    return ("{" + ", ".join(f"{json.dumps(k)}: {v}" for k, v in fields.items()) + "}").encode()


def _strict(text: str):
    """Parse as strict JSON: NaN / Infinity are refused like a browser's JSON.parse would."""

    def refuse(token: str):
        raise ValueError(f"non-standard JSON token {token}")

    return json.loads(text, parse_constant=refuse)


@pytest.fixture(scope="module")
def targets(sqlite_stack):
    """Ids the paths need: a run with a pending proposal, and an account."""
    stack = sqlite_stack
    run = stack.http.post("/api/runs", json={"name": "hostile bodies", "total_episodes": 2, "stage_episodes": 2}).json()
    stack.wait_state(run["id"], "awaiting_review", timeout=120)
    proposal = stack.run(run["id"])["latest_proposal"]["id"]
    user = next(u for u in stack.http.get("/api/users").json() if u["username"] == "admin")
    return {"run": run["id"], "proposal": proposal, "user": user["id"]}


def _stored(stack) -> str:
    return json.dumps([stack.http.get("/api/runs").json(), stack.http.get("/api/users").json()], sort_keys=True)


@pytest.mark.parametrize("route", sorted(FIELDS))
def test_hostile_values_are_clear_4xx_and_change_nothing(sqlite_stack, targets, route):
    stack = sqlite_stack
    url = route.format(**targets)
    before = _stored(stack)

    @given(fields=st.dictionaries(st.sampled_from(FIELDS[route]), st.sampled_from(HOSTILE), min_size=1, max_size=3))
    @settings(max_examples=15, deadline=None, suppress_health_check=list(HealthCheck), database=None)
    def send(fields):
        response = stack.http.request(
            METHOD.get(route, "POST"), url, content=_body(fields), headers={"Content-Type": "application/json"}
        )
        assert 400 <= response.status_code < 500, f"{route} {fields}: {response.status_code} {response.text[:300]}"
        detail = _strict(response.text)["detail"]
        if response.status_code == 422:
            named = {str(part) for error in detail for part in error["loc"]}
            assert named & set(fields), f"{route} {fields}: the 422 names none of the fields: {detail}"

    send()
    assert _stored(stack) == before
