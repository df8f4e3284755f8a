"""Review and control of a run: check edited reward code, approval policy, pause/resume/stop, audit, calls."""

from __future__ import annotations

from fastapi import APIRouter

from learningflow import runs
from learningflow.api.deps import ActorDep, DispatcherDep, SessionDep
from learningflow.reports.views import agent_call_view, audit_trail, run_agent_calls, run_view
from learningflow.reward import check_edit
from learningflow.schemas import (
    AgentCallDetail,
    AgentCallView,
    AuditEntry,
    CodeCheck,
    EditCheckView,
    RunAction,
    RunUpdate,
    RunView,
)
from learningflow.store.models import AgentCall, ApprovalMode, Proposal

router = APIRouter(tags=["review"])


@router.post("/api/proposals/{proposal_id}/validate", response_model=EditCheckView)
def validate(proposal_id: int, body: CodeCheck, session: SessionDep) -> dict:
    proposal = runs.get_row(session, Proposal, proposal_id, "proposal")
    scenario = runs.get_run(session, proposal.run_id).scenario
    return check_edit(body.reward_code, scenario).to_dict()


@router.put("/api/runs/{run_id}/approval-mode", response_model=RunView)
def set_approval_mode(run_id: int, body: RunUpdate, actor: ActorDep, dispatcher: DispatcherDep) -> dict:
    return run_view(runs.set_approval_mode(run_id, ApprovalMode(body.approval_mode), actor, dispatcher))


@router.post("/api/runs/{run_id}/control", response_model=RunView)
def control(run_id: int, body: RunAction, actor: ActorDep, dispatcher: DispatcherDep) -> dict:
    return run_view(runs.control_run(run_id, body.action, actor, dispatcher))


@router.get("/api/runs/{run_id}/audit", response_model=list[AuditEntry])
def audit(run_id: int, session: SessionDep) -> list[dict]:
    runs.get_run(session, run_id)
    return audit_trail(session, run_id)


@router.get("/api/runs/{run_id}/agent-calls", response_model=list[AgentCallView])
def list_agent_calls(run_id: int, session: SessionDep) -> list[dict]:
    runs.get_run(session, run_id)
    return [agent_call_view(c) for c in run_agent_calls(session, run_id)]


@router.get("/api/agent-calls/{call_id}", response_model=AgentCallDetail)
def read_agent_call(call_id: int, session: SessionDep) -> dict:
    call = runs.get_row(session, AgentCall, call_id, "agent call")
    return agent_call_view(call, with_text=True)
