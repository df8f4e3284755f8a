"""JSON API for proposals: read, approve (optionally edited), reject with a comment."""

from __future__ import annotations

from fastapi import APIRouter

from learningflow import runs
from learningflow.api.deps import ActorDep, DispatcherDep, SessionDep
from learningflow.reports.views import agent_calls, proposal_view
from learningflow.schemas import Approve, ApproveResult, ProposalDetail, Reject, RejectResult
from learningflow.store.models import Proposal

router = APIRouter(prefix="/api/proposals", tags=["proposals"])


@router.get("/{proposal_id}", response_model=ProposalDetail)
def read_proposal(proposal_id: int, session: SessionDep) -> dict:
    proposal = runs.get_row(session, Proposal, proposal_id, "proposal")
    calls = [c.model_dump(exclude={"prompt", "response"}) for c in agent_calls(session, proposal_id)]
    return {**proposal_view(proposal, runs.get_run(session, proposal.run_id)), "agent_calls": calls}


@router.post("/{proposal_id}/approve", response_model=ApproveResult)
def approve(proposal_id: int, body: Approve, actor: ActorDep, dispatcher: DispatcherDep) -> dict:
    """Approve; edited code is checked and dry-run first, and a failing edit (422) blocks the approval."""
    stage = runs.approve(proposal_id, actor, dispatcher, reward_code=body.reward_code, comment=body.comment)
    return {"proposal_id": proposal_id, "status": "approved", "stage_index": stage.index}


@router.post("/{proposal_id}/reject", response_model=RejectResult)
def reject(proposal_id: int, body: Reject, actor: ActorDep, dispatcher: DispatcherDep) -> dict:
    runs.reject(proposal_id, actor, body.comment, dispatcher)
    return {"proposal_id": proposal_id, "status": "rejected"}
