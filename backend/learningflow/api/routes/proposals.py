"""JSON API for proposals: read, approve (optionally edited), reject with a comment."""

from __future__ import annotations

from fastapi import APIRouter

from learningflow import workflow
from learningflow.api.deps import ActorDep, DispatcherDep, SessionDep
from learningflow.api.routes.review import check_edit, rejected_edit
from learningflow.reports.views import agent_calls, proposal_view
from learningflow.schemas import Approve, Reject
from learningflow.store.models import Proposal

router = APIRouter(prefix="/api/proposals", tags=["proposals"])


@router.get("/{proposal_id}")
def read_proposal(proposal_id: int, session: SessionDep) -> dict:
    proposal = workflow.get_row(session, Proposal, proposal_id, "proposal")
    calls = [c.model_dump(exclude={"prompt", "response"}) for c in agent_calls(session, proposal_id)]
    return {**proposal_view(proposal, workflow.get_run(session, proposal.run_id)), "agent_calls": calls}


@router.post("/{proposal_id}/approve")
def approve(proposal_id: int, body: Approve, actor: ActorDep, dispatcher: DispatcherDep, session: SessionDep):
    """Approve; edited code is re-validated and dry-run first, and a failing edit (422) blocks the approval."""
    proposal = session.get(Proposal, proposal_id)
    if proposal is not None and body.reward_code and body.reward_code.strip():
        check = check_edit(body.reward_code, workflow.get_run(session, proposal.run_id).scenario)
        if not check["ok"]:
            return rejected_edit(check)
    stage = workflow.approve(proposal_id, actor, dispatcher, reward_code=body.reward_code, comment=body.comment)
    return {"proposal_id": proposal_id, "status": "approved", "stage_index": stage.index}


@router.post("/{proposal_id}/reject")
def reject(proposal_id: int, body: Reject, actor: ActorDep, dispatcher: DispatcherDep) -> dict:
    workflow.reject(proposal_id, actor, body.comment, dispatcher)
    return {"proposal_id": proposal_id, "status": "rejected"}
