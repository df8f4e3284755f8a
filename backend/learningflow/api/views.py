"""Plain-dict views of stored rows, shared by the JSON API and the pages."""

from __future__ import annotations

from sqlmodel import Session, select

from learningflow.store.models import AgentCall, Decision, Proposal, Run
from learningflow.workflow import progress, unified_diff


def run_view(run: Run) -> dict:
    return {
        "id": run.id,
        "name": run.name,
        "scenario": run.scenario,
        "method": run.method,
        "agent_team": run.agent_team,
        "approval_mode": run.approval_mode,
        "state": run.state,
        "error": run.error,
        "stage_episodes": run.stage_episodes,
        "active_cell": run.active_cell,
        "timesteps_done": run.timesteps_done,
        "created_at": run.created_at.isoformat(),
        **progress(run),
    }


def proposal_view(proposal: Proposal) -> dict:
    return {
        "id": proposal.id,
        "run_id": proposal.run_id,
        "stage_index": proposal.stage_index,
        "status": proposal.status,
        "team_label": proposal.team_label,
        "curriculum_cell": proposal.curriculum_cell,
        "curriculum_analysis": proposal.curriculum_analysis,
        "curriculum_rationale": proposal.curriculum_rationale,
        "reward_analysis": proposal.reward_analysis,
        "reward_code": proposal.reward_code,
        "base_reward_code": proposal.base_reward_code,
        "diff": unified_diff(proposal.base_reward_code, proposal.reward_code),
        "error": proposal.error,
        "created_at": proposal.created_at.isoformat(),
    }


def decision_view(d: Decision) -> dict:
    return {
        "id": d.id,
        "proposal_id": d.proposal_id,
        "action": d.action,
        "actor": d.actor,
        "comment": d.comment,
        "code_hash": d.code_hash,
        "created_at": d.created_at.isoformat(),
    }


def latest_proposal(session: Session, run_id: int) -> Proposal | None:
    return session.exec(select(Proposal).where(Proposal.run_id == run_id).order_by(Proposal.id.desc())).first()


def decisions(session: Session, run_id: int) -> list[Decision]:
    return list(session.exec(select(Decision).where(Decision.run_id == run_id).order_by(Decision.id)).all())


def agent_calls(session: Session, proposal_id: int) -> list[AgentCall]:
    return list(
        session.exec(select(AgentCall).where(AgentCall.proposal_id == proposal_id).order_by(AgentCall.id)).all()
    )
