"""JSON API for runs: list, create, read, episodes."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Query, Response
from sqlmodel import select

from learningflow import runs
from learningflow.api.deps import ActorDep, DispatcherDep, SessionDep
from learningflow.reports.runs_list import find_runs
from learningflow.reports.views import (
    decision_view,
    decisions,
    latest_proposal,
    open_failure_id,
    proposal_view,
    run_view,
)
from learningflow.schemas import (
    EpisodeView,
    ProposalView,
    RunAnnotate,
    RunCreate,
    RunDeleted,
    RunDetail,
    RunQuery,
    RunView,
)
from learningflow.store.models import Episode, Proposal

router = APIRouter(prefix="/api/runs", tags=["runs"])


@router.get("", response_model=list[RunView])
def list_runs(session: SessionDep, response: Response, query: Annotated[RunQuery, Query()]) -> list[dict]:
    """Runs, newest first; search and filter them, sort, and ask for a page (X-Total-Count: all matches)."""
    found, total = find_runs(session, query)
    response.headers["X-Total-Count"] = str(total)
    return [run_view(r) for r in found]


@router.patch("/{run_id}", response_model=RunView)
def annotate_run(run_id: int, body: RunAnnotate, session: SessionDep) -> dict:
    """Set a run's tags, notes or archived flag (what the body leaves out stays)."""
    run = runs.get_run(session, run_id)
    for field, value in body.model_dump(exclude_none=True).items():
        setattr(run, field, value)
    session.add(run)
    session.commit()
    session.refresh(run)
    return run_view(run)


@router.delete("/{run_id}", response_model=RunDeleted)
def delete_run(run_id: int) -> dict:
    """Delete an ended run with its episodes, proposals, checkpoints and replays (a living one: stop it first)."""
    runs.delete_run(run_id)
    return {"run_id": run_id, "deleted": True}


@router.post("", status_code=201, response_model=RunView)
def create_run(data: RunCreate, dispatcher: DispatcherDep) -> dict:
    return run_view(runs.create_run(data, dispatcher))


@router.get("/{run_id}", response_model=RunDetail)
def read_run(run_id: int, session: SessionDep) -> dict:
    run = runs.get_run(session, run_id)
    proposal = latest_proposal(session, run_id)
    return {
        **run_view(run),
        "latest_proposal": proposal_view(proposal, run, open_failure_id(session, run)) if proposal else None,
        "decisions": [decision_view(d) for d in decisions(session, run_id)],
    }


@router.post("/{run_id}/resume", response_model=RunView)
def resume_run(run_id: int, actor: ActorDep, dispatcher: DispatcherDep) -> dict:
    """Resume a paused run (e.g. after the LLM provider was unreachable); same as control action "resume"."""
    return run_view(runs.control_run(run_id, "resume", actor, dispatcher))


@router.get("/{run_id}/proposals", response_model=list[ProposalView])
def list_proposals(run_id: int, session: SessionDep) -> list[dict]:
    run = runs.get_run(session, run_id)
    rows = session.exec(select(Proposal).where(Proposal.run_id == run_id).order_by(Proposal.id)).all()
    failure_id = open_failure_id(session, run)
    return [proposal_view(p, run, failure_id) for p in rows]


@router.get("/{run_id}/episodes", response_model=list[EpisodeView])
def list_episodes(run_id: int, session: SessionDep, after: int = -1, limit: int = 1000) -> list[dict]:
    runs.get_run(session, run_id)
    rows = session.exec(
        select(Episode)
        .where(Episode.run_id == run_id, Episode.index > after)
        .order_by(Episode.index)
        .limit(min(max(limit, 1), 10_000))
    ).all()
    return [e.model_dump(exclude={"id", "run_id"}) for e in rows]
