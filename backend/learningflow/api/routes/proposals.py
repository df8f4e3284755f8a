"""JSON API for proposals: read, approve (optionally with the reviewer's reward, cell, eps), reject with
feedback, re-plan a failed round."""

from __future__ import annotations

from fastapi import APIRouter

from learningflow import runs
from learningflow.api.deps import ActorDep, DispatcherDep, SessionDep
from learningflow.reports.views import agent_calls, open_failure_id, proposal_view
from learningflow.schemas import Approve, ApproveResult, ProposalDetail, Reject, RejectResult, Replan, ReplanResult
from learningflow.store.models import Proposal

router = APIRouter(prefix="/api/proposals", tags=["proposals"])


@router.get("/{proposal_id}", response_model=ProposalDetail)
def read_proposal(proposal_id: int, session: SessionDep) -> dict:
    proposal = runs.get_row(session, Proposal, proposal_id, "proposal")
    calls = [c.model_dump(exclude={"prompt", "response"}) for c in agent_calls(session, proposal_id)]
    run = runs.get_run(session, proposal.run_id)
    return {**proposal_view(proposal, run, open_failure_id(session, run)), "agent_calls": calls}


@router.post("/{proposal_id}/approve", response_model=ApproveResult)
def approve(proposal_id: int, body: Approve, actor: ActorDep, dispatcher: DispatcherDep) -> dict:
    """Approve, optionally with edited code (checked and dry-run first: a failing edit, 422, blocks it), another
    curriculum cell or this stage's eps. A failed round is approved with your reward_code or keep_active_reward
    (and a curriculum_cell if it chose none)."""
    stage = runs.approve(proposal_id, actor, dispatcher, body)
    return {"proposal_id": proposal_id, "status": "approved", "stage_index": stage.index}


@router.post("/{proposal_id}/reject", response_model=RejectResult)
def reject(proposal_id: int, body: Reject, actor: ActorDep, dispatcher: DispatcherDep) -> dict:
    """Reject with a comment and/or structured feedback; the agents propose again with both."""
    runs.reject(proposal_id, actor, body, dispatcher)
    return {"proposal_id": proposal_id, "status": "rejected"}


@router.post("/{proposal_id}/replan", response_model=ReplanResult)
def replan(proposal_id: int, body: Replan, actor: ActorDep, dispatcher: DispatcherDep) -> dict:
    """Plan a failed round again, by the run's agent team or the one named."""
    decision = runs.replan(proposal_id, actor, dispatcher, body)
    return {"proposal_id": proposal_id, "status": "replanned", "decision_id": decision.id}
