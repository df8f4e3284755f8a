"""Review and control of a run: re-validate edited reward code, approval policy, pause/resume/stop, audit, calls."""

from __future__ import annotations

import re

from fastapi import APIRouter
from fastapi.responses import JSONResponse
from pydantic import BaseModel, ConfigDict, Field

from learningflow import workflow
from learningflow.api.deps import ActorDep, DispatcherDep, SessionDep
from learningflow.reports.views import agent_call_view, audit_trail, run_agent_calls, run_view
from learningflow.schemas import RunAction, RunUpdate
from learningflow.store.models import AgentCall, ApprovalMode, Proposal

router = APIRouter(tags=["review"])

_LINE = re.compile(r"^line (\d+): ")


class CodeCheck(BaseModel):
    model_config = ConfigDict(extra="forbid")

    reward_code: str = Field(min_length=1, max_length=50_000)


def check_edit(code: str, scenario: str) -> dict:
    """Validate and dry-run edited reward code: {ok, errors: [{line, message}], warnings} for the editor."""
    from learningflow.agents.sandbox import SandboxEnvironmentError, check_reward

    try:
        report = check_reward(code, scenario)
    except SandboxEnvironmentError as exc:  # not the code's fault: say so, and still block the approval
        return {"ok": False, "errors": [{"line": None, "message": f"the sandbox could not run: {exc}"}], "warnings": []}
    errors = []
    for text in report.errors:
        m = _LINE.match(text)
        errors.append({"line": int(m.group(1)) if m else None, "message": text})
    return {"ok": report.ok, "errors": errors, "warnings": list(report.warnings)}


def rejected_edit(check: dict) -> JSONResponse:
    first = check["errors"][0]["message"] if check["errors"] else "the edited reward code failed its checks"
    return JSONResponse(
        status_code=422, content={"detail": f"edited reward code is rejected: {first}", "errors": check["errors"]}
    )


@router.post("/api/proposals/{proposal_id}/validate")
def validate(proposal_id: int, body: CodeCheck, session: SessionDep) -> dict:
    proposal = workflow.get_row(session, Proposal, proposal_id, "proposal")
    scenario = workflow.get_run(session, proposal.run_id).scenario
    return check_edit(body.reward_code, scenario)


@router.put("/api/runs/{run_id}/approval-mode")
def set_approval_mode(run_id: int, body: RunUpdate, actor: ActorDep, dispatcher: DispatcherDep) -> dict:
    return run_view(workflow.set_approval_mode(run_id, ApprovalMode(body.approval_mode), actor, dispatcher))


@router.post("/api/runs/{run_id}/control")
def control(run_id: int, body: RunAction, actor: ActorDep, dispatcher: DispatcherDep) -> dict:
    return run_view(workflow.control_run(run_id, body.action, actor, dispatcher))


@router.get("/api/runs/{run_id}/audit")
def audit(run_id: int, session: SessionDep) -> list[dict]:
    workflow.get_run(session, run_id)
    return audit_trail(session, run_id)


@router.get("/api/runs/{run_id}/agent-calls")
def list_agent_calls(run_id: int, session: SessionDep) -> list[dict]:
    workflow.get_run(session, run_id)
    return [agent_call_view(c) for c in run_agent_calls(session, run_id)]


@router.get("/api/agent-calls/{call_id}")
def read_agent_call(call_id: int, session: SessionDep) -> dict:
    call = workflow.get_row(session, AgentCall, call_id, "agent call")
    return agent_call_view(call, with_text=True)
