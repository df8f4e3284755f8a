"""Over real HTTP against the live embedded stack: after a stage really trained, the read routes send every
key and value their endpoint builds (called here in-process on the stack's own database), and the bodies
validate against the response models."""

from __future__ import annotations

import pytest
from fastapi import Response
from learningflow.auth.service import Principal
from learningflow.schemas import (
    AgentCallDetail,
    AgentCallView,
    AuditEntry,
    EpisodeView,
    ProposalDetail,
    ProposalView,
    RunDetail,
    RunQuery,
    RunView,
    SeriesView,
    TokenView,
    UserView,
)
from pydantic import BaseModel, TypeAdapter

from tests.api.responses import as_sent_before, differences, endpoint

RUN = {"name": "live shapes", "scenario": "merging", "total_episodes": 16, "stage_episodes": 8}


@pytest.fixture
def stack_db(sqlite_stack, monkeypatch):
    """This process reads the stack's database (SQLite in WAL mode: beside the server and the worker)."""
    from learningflow.settings import get_settings
    from learningflow.store.db import engine_for, get_engine

    monkeypatch.setenv("LEARNINGFLOW_DATA_DIR", sqlite_stack.env["LEARNINGFLOW_DATA_DIR"])
    monkeypatch.delenv("DATABASE_URL", raising=False)
    monkeypatch.delenv("REDIS_URL", raising=False)
    get_settings.cache_clear()
    engine_for.cache_clear()
    yield get_engine()
    get_settings.cache_clear()
    engine_for.cache_clear()


def _trained_run(stack) -> tuple[dict, int]:
    """A run whose first stage trained; it waits (paused) on its second proposal, so nothing moves."""
    run = stack.http.post("/api/runs", json=RUN).raise_for_status().json()
    first = stack.wait_for(
        lambda: (p := stack.run(run["id"])["latest_proposal"]) and p["status"] == "pending" and p, what="a proposal"
    )
    stack.http.post(f"/api/proposals/{first['id']}/approve", json={"comment": "go"}).raise_for_status()
    stack.wait_for(
        lambda: (r := stack.run(run["id"]))["state"] == "awaiting_review" and r["stages_done"] == 1 and r,
        what="the second proposal",
    )
    stack.http.post(f"/api/runs/{run['id']}/control", json={"action": "pause"}).raise_for_status()
    return stack.run(run["id"]), first["id"]


def test_live_responses_lose_nothing(sqlite_stack, stack_db):
    from learningflow.api.app import create_app
    from sqlmodel import Session

    stack, app = sqlite_stack, create_app()
    run, first_proposal = _trained_run(stack)
    run_id = run["id"]
    calls = stack.http.get(f"/api/runs/{run_id}/agent-calls").json()
    assert calls, "the planning rounds stored their agent calls"
    me = stack.http.get("/api/auth/me").json()
    with Session(stack_db) as session:
        from learningflow.store.models import User
        from sqlmodel import select

        admin = session.exec(select(User).where(User.username == me["username"])).one()
        principal = Principal(admin.id, admin.username, admin.role, "token")

    checks = [  # (path template, url, endpoint arguments, model of the body)
        ("/api/runs", "/api/runs", {"query": RunQuery(), "response": Response()}, list[RunView]),
        ("/api/runs/{run_id}", f"/api/runs/{run_id}", {"run_id": run_id}, RunDetail),
        ("/api/runs/{run_id}/proposals", f"/api/runs/{run_id}/proposals", {"run_id": run_id}, list[ProposalView]),
        (
            "/api/runs/{run_id}/episodes",
            f"/api/runs/{run_id}/episodes",
            {"run_id": run_id, "after": -1, "limit": 1000},
            list[EpisodeView],
        ),
        (
            "/api/runs/{run_id}/series",
            f"/api/runs/{run_id}/series?max_points=10",
            {"run_id": run_id, "max_points": 10},
            SeriesView,
        ),
        ("/api/runs/{run_id}/audit", f"/api/runs/{run_id}/audit", {"run_id": run_id}, list[AuditEntry]),
        ("/api/runs/{run_id}/agent-calls", f"/api/runs/{run_id}/agent-calls", {"run_id": run_id}, list[AgentCallView]),
        (
            "/api/agent-calls/{call_id}",
            f"/api/agent-calls/{calls[0]['id']}",
            {"call_id": calls[0]["id"]},
            AgentCallDetail,
        ),
        (
            "/api/proposals/{proposal_id}",
            f"/api/proposals/{first_proposal}",
            {"proposal_id": first_proposal},
            ProposalDetail,
        ),
        ("/api/users", "/api/users", {}, list[UserView]),
        ("/api/auth/tokens", "/api/auth/tokens", {"principal": principal}, list[TokenView]),
    ]
    problems = []
    for path, url, kwargs, model in checks:
        body = stack.http.get(url).raise_for_status().json()
        with Session(stack_db) as session:
            raw = endpoint(app, "GET", path)(session=session, **kwargs)
        problems += differences(as_sent_before(raw), body, f"GET {url}")
        TypeAdapter(model).validate_python(body)  # and the body is what the schema says
        problems += [f"GET {url}: {gap}" for gap in _missing_fields(model, body)]
    assert problems == []

    assert run["state"] == "paused" and run["stages_done"] == 1 and run["latest_proposal"]["stage_index"] == 1
    assert [d["action"] for d in run["decisions"]] == ["approve"] and run["decisions"][0]["comment"] == "go"
    episodes = stack.http.get(f"/api/runs/{run_id}/episodes").json()
    assert len(episodes) == 8 and all(e["components"] for e in episodes)


def _missing_fields(model, body) -> list[str]:
    """Fields of the model the body lacks (a field with a default would hide a key the route never sends)."""
    if isinstance(body, list):
        (item,) = model.__args__
        return [gap for entry in body for gap in _missing_fields(item, entry)]
    assert isinstance(model, type) and issubclass(model, BaseModel)
    return sorted(set(model.model_fields) - set(body))
