"""Server-rendered pages: run list and new-run form, run page, proposal review page, compare page."""

from __future__ import annotations

import json
from typing import Annotated
from urllib.parse import urlencode

from fastapi import APIRouter, Query, Request
from fastapi.responses import HTMLResponse, RedirectResponse
from pydantic import ValidationError
from sqlalchemy import func
from sqlmodel import Session, select

from learningflow.agents.registry import TEAMS
from learningflow.api.deps import DispatcherDep, SessionDep
from learningflow.api.routes.preferences import run_preferences
from learningflow.api.routes.reports import replay_view
from learningflow.api.templating import templates
from learningflow.reports import compare
from learningflow.reports.runs_list import find_runs
from learningflow.reports.series import run_series
from learningflow.reports.steering import steering_view
from learningflow.reports.views import (
    agent_call_view,
    audit_trail,
    evaluation_view,
    latest_proposal,
    open_failure_id,
    proposal_view,
    proposals,
    run_agent_calls,
    run_view,
)
from learningflow.rl.presets import PRESETS
from learningflow.rl.settings import ALGORITHMS
from learningflow.runs import WorkflowError, create_run, get_row, get_run
from learningflow.schemas import RunCreate, RunQuery
from learningflow.schemas.review_requests import PREFERENCE_TAGS
from learningflow.sim.curriculum import all_cell_keys
from learningflow.sim.scenarios import SCENARIOS
from learningflow.store.models import Proposal, Replay, RunEvent, RunState

router = APIRouter(include_in_schema=False)

FORM_FIELDS = (
    "name",
    "scenario",
    "method",
    "algorithm",
    "total_episodes",
    "stage_episodes",
    "reward_interval",
    "eps_schedule.start",
    "eps_schedule.decay",
    "eps_schedule.floor",
    "approval_mode",
    "seed",
)
APPROVAL_MODES = {
    "manual": "manual: a person reviews curriculum and reward",
    "auto_curriculum": "manual reward, automatic curriculum",
    "auto": "fully automatic (the paper's mode)",
}


def _index(
    request: Request,
    session,
    form: dict | None = None,
    errors: dict | None = None,
    status: int = 200,
    query: RunQuery | None = None,
):
    query = (query or RunQuery()).model_copy(update={"page": (query.page if query else None) or 1})
    found, total = find_runs(session, query)
    pages = max(1, -(-total // query.per_page))
    filters = query.model_dump(exclude={"page"}, exclude_defaults=True)
    return templates.TemplateResponse(
        request,
        "index.html",
        {
            "runs": [run_view(r) for r in found],
            "query": query,
            "total": total,
            "pages": pages,
            "page_link": lambda page: "/?" + urlencode({**filters, "page": page}),
            "filtered": bool(filters),
            "states": [s.value for s in RunState],
            "teams": list(TEAMS),
            "scenarios": list(SCENARIOS),
            "modes": APPROVAL_MODES,
            "methods": {name: preset.label for name, preset in PRESETS.items()},
            "algorithms": ALGORITHMS,
            "form": form or _flat(RunCreate().model_dump()),
            "errors": errors or {},
        },
        status_code=status,
    )


def _flat(data: dict, prefix: str = "") -> dict:
    """{"eps_schedule": {"start": 0.3}} -> {"eps_schedule.start": 0.3}: the form's field names."""
    out = {}
    for key, value in data.items():
        if isinstance(value, dict):
            out.update(_flat(value, f"{prefix}{key}."))
        else:
            out[prefix + key] = value
    return out


def _nested(form: dict) -> dict:
    """The inverse of `_flat` for the filled-in fields (empty ones take the defaults)."""
    out: dict = {}
    for key, value in form.items():
        if value == "":
            continue
        *parents, leaf = key.split(".")
        node = out
        for parent in parents:
            node = node.setdefault(parent, {})
        node[leaf] = value
    return out


@router.get("/", response_class=HTMLResponse)
def index(request: Request, session: SessionDep, query: Annotated[RunQuery, Query()]):
    return _index(request, session, query=query)


@router.post("/runs", response_class=HTMLResponse)
async def create_run_form(request: Request, session: SessionDep, dispatcher: DispatcherDep):
    raw = await request.form()
    form = {k: raw.get(k, "") for k in FORM_FIELDS}
    try:
        payload = RunCreate.model_validate(_nested(form))
    except ValidationError as exc:
        errors = {}
        for err in exc.errors():
            field = ".".join(map(str, err["loc"])) or "form"
            errors.setdefault(field, err["msg"].removeprefix("Value error, "))
        return _index(request, session, form=form, errors=errors, status=422)
    run = create_run(payload, dispatcher)
    return RedirectResponse(f"/runs/{run.id}", status_code=303)


PICKER_RUNS = 200  # runs the compare page offers to tick (the newest); others by id in the address


def candidate_policies(proposal: Proposal | None) -> list[dict]:
    """The latest proposal's reward candidates whose short-evaluation policy was kept (replayable)."""
    if proposal is None:
        return []
    kept = [c for c in proposal.candidates or [] if (c.get("evaluation") or {}).get("checkpoint")]
    return [{"proposal_id": proposal.id, "index": c["index"]} for c in kept]


def last_event_id(session: Session, run_id: int) -> int:
    return session.exec(select(func.max(RunEvent.id)).where(RunEvent.run_id == run_id)).one() or 0


@router.get("/runs/{run_id}", response_class=HTMLResponse)
def run_page(run_id: int, request: Request, session: SessionDep):
    run = get_run(session, run_id)
    after = last_event_id(session, run_id)  # read first: the series may only be newer, never older
    proposal = latest_proposal(session, run_id)
    failure_id = open_failure_id(session, run)
    return templates.TemplateResponse(
        request,
        "run.html",
        {
            "run": run_view(run),
            "modes": APPROVAL_MODES,
            "methods": {name: preset.label for name, preset in PRESETS.items()},
            "algorithms": ALGORITHMS,
            "proposal": proposal_view(proposal, run, failure_id) if proposal else None,
            "proposals": [proposal_view(p, run, failure_id) for p in reversed(proposals(session, run_id))],
            "steering": steering_view(session, run),
            "audit": audit_trail(session, run_id),
            "calls": [agent_call_view(c) for c in run_agent_calls(session, run_id)],
            "evaluation": evaluation_view(session, run_id),
            "replays": [replay_view(r) for r in session.exec(select(Replay).where(Replay.run_id == run_id)).all()],
            "preferences": run_preferences(session, run_id),
            "preference_tags": PREFERENCE_TAGS,
            "candidate_policies": candidate_policies(proposal),
            "cells": all_cell_keys(),
            "series_json": json.dumps(run_series(session, run_id)),
            "after": after,
        },
    )


@router.get("/runs/{run_id}/proposal-panel", response_class=HTMLResponse)
def proposal_panel(run_id: int, request: Request, session: SessionDep):
    """The review panel of the latest proposal alone, for the live page to swap in."""
    run = get_run(session, run_id)
    proposal = latest_proposal(session, run_id)
    return templates.TemplateResponse(
        request,
        "_proposal.html",
        {
            "run": run_view(run),
            "proposal": proposal_view(proposal, run, open_failure_id(session, run)) if proposal else None,
            "steering": steering_view(session, run),
        },
    )


@router.get("/proposals/{proposal_id}", response_class=HTMLResponse)
def proposal_page(proposal_id: int, request: Request, session: SessionDep):
    proposal = get_row(session, Proposal, proposal_id, "proposal")
    run = get_run(session, proposal.run_id)
    return templates.TemplateResponse(
        request,
        "proposal.html",
        {
            "run": run_view(run),
            "proposal": proposal_view(proposal, run, open_failure_id(session, run)),
            "steering": steering_view(session, run),
        },
    )


@router.get("/compare", response_class=HTMLResponse)
def compare_page(request: Request, session: SessionDep, runs: Annotated[list[int], Query()] = []):  # noqa: B006
    error, status = "", 200
    try:  # a bad selection (too many runs, one that is gone) is said on the page, with the form to fix it
        chosen = [get_run(session, run_id) for run_id in (compare.chosen_ids(runs) if runs else [])]
    except WorkflowError as exc:
        chosen, error, status = [], str(exc), exc.status_code
    newest, total = find_runs(session, RunQuery(page=1, per_page=PICKER_RUNS))  # the picker scales: newest only
    picked = [r for r in chosen if r.id not in {n.id for n in newest}]
    all_runs = [run_view(r) for r in picked + newest]
    series = {r.id: run_series(session, r.id, max_points=compare.COMPARE_POINTS) for r in chosen}
    evaluations = {r.id: evaluation_view(session, r.id) for r in chosen}
    return templates.TemplateResponse(
        request,
        "compare.html",
        {
            "runs": [run_view(r) for r in chosen],
            "config": compare.config_rows([run_view(r) for r in chosen]),
            "all_runs": all_runs,
            "more_runs": max(0, total - len(newest)),
            "chosen_ids": [r.id for r in chosen],
            "error": error,
            "evaluations": evaluations,
            "series_json": json.dumps({str(k): v for k, v in series.items()}),
        },
        status_code=status,
    )
