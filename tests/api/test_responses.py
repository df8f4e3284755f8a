"""The response models change nothing the routes return: every key and value the endpoint function builds
reaches the client unchanged (no key dropped by a model that does not know it, no int turned into a float).

In-process on a fresh database (TestClient, the follow-up work recorded instead of queued) for every JSON
route, and over real HTTP against the live embedded stack for the read routes on a run that really trained.
"""

from __future__ import annotations

from datetime import UTC, datetime
from types import SimpleNamespace

import pytest
from fastapi import Response
from fastapi.testclient import TestClient
from learningflow import runs
from learningflow.auth import service
from learningflow.auth.service import Principal
from learningflow.reports.views import agent_call_view, run_view
from learningflow.reward import check_edit
from learningflow.schemas import RunDetail, RunQuery, RunView
from learningflow.store.db import get_engine, session_scope
from learningflow.store.models import AgentCall, ApiToken, Episode, Evaluation, Replay, Role, User
from sqlmodel import Session, select

from tests.api.responses import as_sent_before, differences, endpoint
from tests.support.dispatch import RecordingDispatcher

RUN = {"name": "shapes", "scenario": "merging", "total_episodes": 16, "stage_episodes": 8}
BROKEN = "def reward(state):\n    return (\n"


@pytest.fixture
def api(data_dir):
    """The app in-process, signed in as an admin by API token; dispatched work is recorded, not sent."""
    from learningflow.api.app import create_app
    from learningflow.api.deps import get_dispatcher

    with session_scope() as session:
        user = service.create_user(session, "admin", "correct horse battery", Role.admin)
        _, token = service.create_token(session, user, "tests")
        principal = Principal(user.id, user.username, user.role, "token")
    app = create_app()
    queue = RecordingDispatcher()
    app.dependency_overrides[get_dispatcher] = lambda: queue
    with TestClient(app, headers={"Authorization": f"Bearer {token}"}) as client:
        yield SimpleNamespace(app=app, client=client, queue=queue, principal=principal)


def _send(api, method: str, url: str, **kwargs) -> object:
    response = api.client.request(method, url, **kwargs)
    assert response.status_code < 300, f"{method} {url}: {response.status_code} {response.text[:300]}"
    return response.json()


def _same_as_endpoint(api, path: str, url: str | None = None, **kwargs) -> list[str]:
    """GET `url` (default: `path`) and call the route's endpoint with `kwargs` and a session: the differences."""
    body = _send(api, "GET", url or path)
    with Session(get_engine()) as session:
        raw = endpoint(api.app, "GET", path)(session=session, **kwargs)
        return differences(as_sent_before(raw), body, f"GET {url or path}")


def _same(expected, body, where: str) -> list[str]:
    return differences(as_sent_before(expected), body, where)


def _seed_results(run_id: int) -> tuple[int, int]:
    """Episodes of stage 0, an S/C/TO matrix and a replay, as the worker would store them."""
    with session_scope() as session:
        for i in range(8):
            session.add(
                Episode(
                    run_id=run_id,
                    stage_index=0,
                    index=i,
                    outcome=("success", "collision", "timeout")[i % 3],
                    ret=0.5 * i - 1,
                    components={"progress": 0.25 * i, "success": float(i % 3 == 0), "collision": -float(i % 3 == 1)},
                    length=10 + i,
                    cell="empty/normal",
                    eps_pick=i % 2 == 0,
                    timestep=100 * (i + 1),
                    wall_time=0.1 * i,
                )
            )
        cells = [
            {
                "scenario": "merging",
                "density": "empty",
                "episodes": 2,
                "success": 1,
                "collision": 1,
                "timeout": 0,
                "seconds": 1.5,
            }
        ]
        evaluation = Evaluation(
            run_id=run_id,
            checkpoint="/ckpt/stage-0.zip",
            algorithm="ppo",
            episodes_per_cell=2,
            cells=cells,
            seconds=1.5,
        )
        replay = Replay(
            run_id=run_id,
            stage_index=0,
            cell="empty/normal",
            seed=3,
            outcome="success",
            frames=2,
            data={"lanes": [], "frames": [{"ego": [0, 0, 0, 1], "others": [], "reward": 0.0}] * 2, "dt": 0.2},
        )
        session.add(evaluation)
        session.add(replay)
        session.flush()
        return evaluation.id, replay.id


def test_every_json_route_returns_what_its_endpoint_built(api, monkeypatch):
    problems: list[str] = []

    # runs: create, plan (the offline team, in-process), read
    created = _send(api, "POST", "/api/runs", json=RUN)
    run_id = created["id"]
    with session_scope() as session:
        problems += _same(run_view(runs.get_run(session, run_id)), created, "POST /api/runs")
    assert api.queue.sent == [("plan", run_id)]
    proposal = runs.plan(run_id, api.queue)
    assert proposal is not None

    # review: check edited code, approve, controls, policy
    broken = _send(api, "POST", f"/api/proposals/{proposal.id}/validate", json={"reward_code": BROKEN})
    assert broken["ok"] is False and broken["errors"]
    problems += _same(check_edit(BROKEN, "merging").to_dict(), broken, "POST validate (broken)")
    good = _send(api, "POST", f"/api/proposals/{proposal.id}/validate", json={"reward_code": proposal.reward_code})
    assert good["ok"] is True and set(good) == {"ok", "errors", "warnings"}
    approved = _send(api, "POST", f"/api/proposals/{proposal.id}/approve", json={})
    problems += _same({"proposal_id": proposal.id, "status": "approved", "stage_index": 0}, approved, "approve")
    for action in ("pause", "resume"):  # training: a pause is requested for the stage boundary, then withdrawn
        body = _send(api, "POST", f"/api/runs/{run_id}/control", json={"action": action})
        with session_scope() as session:
            problems += _same(run_view(runs.get_run(session, run_id)), body, f"control {action}")
    body = _send(api, "PUT", f"/api/runs/{run_id}/approval-mode", json={"approval_mode": "auto_curriculum"})
    with session_scope() as session:
        problems += _same(run_view(runs.get_run(session, run_id)), body, "approval-mode")

    # a second run, rejected, then paused and resumed (resume re-plans)
    other = _send(api, "POST", "/api/runs", json={**RUN, "name": "rejected"})
    second = runs.plan(other["id"], api.queue)
    rejected = _send(api, "POST", f"/api/proposals/{second.id}/reject", json={"comment": "more progress reward"})
    problems += _same({"proposal_id": second.id, "status": "rejected"}, rejected, "reject")
    runs.plan(other["id"], api.queue)
    _send(api, "POST", f"/api/runs/{other['id']}/control", json={"action": "pause"})
    resumed = _send(api, "POST", f"/api/runs/{other['id']}/resume")
    with session_scope() as session:
        problems += _same(run_view(runs.get_run(session, other["id"])), resumed, "resume")

    # results the worker would store
    evaluation_id, replay_id = _seed_results(run_id)
    with Session(get_engine()) as session:
        call_id = session.exec(select(AgentCall.id).where(AgentCall.run_id == run_id)).first()
    assert call_id is not None

    # evaluations and replays (the fan-out and the simulator stubbed: their bodies are the route's own)
    from learningflow import evaluations
    from learningflow.api.routes import evaluations as evaluation_routes
    from learningflow.reports import replay

    target = {"budget": None, "checkpoint": "/ckpt/stage-0.zip", "selection": {}}
    plan = evaluations.EvaluationPlan(run_id, "awaiting_review", [target], [{"cell": 1}, {"cell": 2}])
    monkeypatch.setattr(evaluations, "start", lambda *_args: plan)
    monkeypatch.setattr(evaluation_routes, "fan_out_evaluation", lambda _plan: None)
    started = _send(api, "POST", f"/api/runs/{run_id}/evaluations", json={"episodes_per_cell": 2})
    expected = {"run_id": run_id, "state": "evaluating", "cells": 2, "checkpoint": "/ckpt/stage-0.zip"}
    problems += _same(expected, started, "POST evaluations")
    with session_scope() as session:
        stored = session.get(Replay, replay_id)
    monkeypatch.setattr(replay, "store_replay", lambda *_args: stored)
    made = _send(api, "POST", f"/api/runs/{run_id}/replays", json={"seed": 3})
    from learningflow.api.routes.reports import replay_view

    problems += _same(replay_view(stored), made, "POST replays")

    # every read route, against its endpoint called directly
    for rid in (run_id, other["id"]):
        problems += _same_as_endpoint(api, "/api/runs/{run_id}", f"/api/runs/{rid}", run_id=rid)
        problems += _same_as_endpoint(api, "/api/runs/{run_id}/proposals", f"/api/runs/{rid}/proposals", run_id=rid)
        problems += _same_as_endpoint(api, "/api/runs/{run_id}/audit", f"/api/runs/{rid}/audit", run_id=rid)
        problems += _same_as_endpoint(api, "/api/runs/{run_id}/agent-calls", f"/api/runs/{rid}/agent-calls", run_id=rid)
    problems += _same_as_endpoint(api, "/api/runs", query=RunQuery(), response=Response())
    problems += _same_as_endpoint(
        api, "/api/runs/{run_id}/episodes", f"/api/runs/{run_id}/episodes", run_id=run_id, after=-1, limit=1000
    )
    problems += _same_as_endpoint(
        api, "/api/runs/{run_id}/series", f"/api/runs/{run_id}/series?max_points=10", run_id=run_id, max_points=10
    )
    problems += _same_as_endpoint(
        api, "/api/runs/{run_id}/evaluations", f"/api/runs/{run_id}/evaluations", run_id=run_id
    )
    problems += _same_as_endpoint(api, "/api/runs/{run_id}/replays", f"/api/runs/{run_id}/replays", run_id=run_id)
    problems += _same_as_endpoint(api, "/api/replays/{replay_id}", f"/api/replays/{replay_id}", replay_id=replay_id)
    problems += _same_as_endpoint(
        api, "/api/proposals/{proposal_id}", f"/api/proposals/{proposal.id}", proposal_id=proposal.id
    )
    problems += _same_as_endpoint(api, "/api/agent-calls/{call_id}", f"/api/agent-calls/{call_id}", call_id=call_id)
    problems += _same_as_endpoint(api, "/api/users")

    # accounts
    token = _send(api, "POST", "/api/auth/tokens", json={"name": "ci"})
    with Session(get_engine()) as session:
        row = session.get(ApiToken, token["id"])
        view = {"id": row.id, "name": row.name, "created_at": row.created_at, "last_used_at": row.last_used_at}
    problems += _same({**view, "token": token["token"]}, token, "POST tokens")
    with session_scope() as session:  # a used token (a time with microseconds, like the database keeps)
        used = session.get(ApiToken, token["id"])
        used.last_used_at = datetime(2030, 1, 2, 3, 4, 5, 678901, tzinfo=UTC)
        session.add(used)
    with Session(get_engine()) as session:
        raw = endpoint(api.app, "GET", "/api/auth/tokens")(principal=api.principal, session=session)
    tokens = _send(api, "GET", "/api/auth/tokens")
    assert any(t["last_used_at"] for t in tokens)
    problems += _same(raw, tokens, "GET tokens")
    revoked = _send(api, "DELETE", f"/api/auth/tokens/{token['id']}")
    problems += _same({"id": token["id"], "revoked": True}, revoked, "DELETE token")
    problems += _same(
        {"username": "admin", "role": "admin", "via": "token"}, _send(api, "GET", "/api/auth/me"), "GET me"
    )
    user = _send(api, "POST", "/api/users", json={"username": "vera", "password": "long enough", "role": "viewer"})
    changed = _send(api, "PATCH", f"/api/users/{user['id']}", json={"role": "reviewer", "disabled": True})
    with Session(get_engine()) as session:
        stored_user = session.get(User, user["id"])
        problems += _same(
            {
                "id": stored_user.id,
                "username": "vera",
                "role": "reviewer",
                "disabled": True,
                "must_change_password": False,
            },
            changed,
            "PATCH user",
        )
    created = {"id": user["id"], "username": "vera", "role": "viewer", "disabled": False, "must_change_password": False}
    problems += _same(created, user, "POST user")

    # meta
    from learningflow import __version__
    from learningflow.sim.curriculum import all_cell_keys
    from learningflow.sim.scenarios import SCENARIOS

    problems += _same({"status": "ok", "version": __version__}, _send(api, "GET", "/health"), "health")
    expected = {"scenarios": list(SCENARIOS), "cells": all_cell_keys()}
    problems += _same(expected, _send(api, "GET", "/api/scenarios"), "scenarios")
    assert problems == []

    # and the data really was there to lose
    run = RunDetail.model_validate(_send(api, "GET", f"/api/runs/{run_id}"))
    assert run.latest_proposal is not None and [d.action for d in run.decisions] == ["approve"]
    audit = _send(api, "GET", f"/api/runs/{run_id}/audit")
    assert len(audit) >= 4 and any(entry["proposal_id"] is None for entry in audit)
    call = _send(api, "GET", f"/api/agent-calls/{call_id}")
    with Session(get_engine()) as session:
        assert call == as_sent_before(agent_call_view(session.get(AgentCall, call_id), with_text=True))
    assert call["prompt"] and call["response"] and "tokens" in call
    assert set(_send(api, "GET", f"/api/runs/{run_id}/series")["components"]) == {"progress", "success", "collision"}


def test_response_models_know_every_key_of_the_views(api):
    """A key added to a view without its model would be dropped: the model's fields are the view's keys."""
    created = _send(api, "POST", "/api/runs", json=RUN)
    with session_scope() as session:
        assert list(run_view(runs.get_run(session, created["id"]))) == list(RunView.model_fields)
    assert list(created) == list(RunView.model_fields)
    detail = _send(api, "GET", f"/api/runs/{created['id']}")
    assert list(detail) == list(RunDetail.model_fields)
