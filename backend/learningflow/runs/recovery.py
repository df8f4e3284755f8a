"""A failed planning round (the agents' replies stayed invalid after the re-asks) is never a dead end: a person
re-plans it (with the same or another agent team) or approves it with their own reward or the active one
(`review.approve`); a run without a person (auto approval) re-plans by itself with backoff, then pauses."""

from __future__ import annotations

from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict
from sqlmodel import Session, col, select

from learningflow import events
from learningflow.agents.registry import TEAMS
from learningflow.runs.dispatch import Dispatcher
from learningflow.runs.errors import WorkflowError, get_row
from learningflow.runs.review import claim_pending
from learningflow.runs.state import set_state
from learningflow.schemas import Replan
from learningflow.store.db import session_scope
from learningflow.store.models import (
    ApprovalMode,
    Decision,
    DecisionAction,
    Proposal,
    ProposalStatus,
    Run,
    RunState,
)

AUTO = "auto"  # the actor of what a run does by itself


class RetrySettings(BaseSettings):
    """How often a run without a reviewer re-plans a failed round (LEARNINGFLOW_REPLAN_MAX_ROUNDS) and how
    long it waits before each (LEARNINGFLOW_REPLAN_BACKOFF_S, doubled every round, at most 10 times it)."""

    model_config = SettingsConfigDict(env_prefix="LEARNINGFLOW_", extra="ignore")

    replan_max_rounds: int = Field(default=3, ge=1)  # failed rounds in a row before the run pauses
    replan_backoff_s: float = Field(default=5.0, ge=0)


def replan(proposal_id: int, actor: str, dispatcher: Dispatcher, body: Replan | None = None) -> Decision:
    """Plan a failed round again (by `body.agent_team` if given); recorded in the audit trail."""
    body = body or Replan()
    with session_scope() as session:
        proposal = get_row(session, Proposal, proposal_id, "proposal")
        if proposal.status != ProposalStatus.failed:
            raise WorkflowError(
                f"proposal {proposal_id} is {proposal.status}; only a failed round is re-planned "
                "(reject a pending proposal with a comment to have the agents propose again)"
            )
        proposal, run = claim_pending(session, proposal_id, ProposalStatus.failed)
        decision = record_replan(session, run, proposal, actor, body.comment, body.agent_team)
        set_state(session, run, RunState.planning)
    events.announce(run.id)
    dispatcher.plan(run.id)
    return decision


def record_replan(
    session: Session, run: Run, proposal: Proposal, actor: str, comment: str = "", team: str | None = None
) -> Decision:
    """The audit entry of a re-planned failed round (and the run's new team, when it changes)."""
    note = comment
    if team is not None and team != run.agent_team:
        if team not in TEAMS:
            raise WorkflowError(f"unknown agent team {team!r}; valid teams: {', '.join(TEAMS)}")
        note = f"agent team {run.agent_team} -> {team}" + (f"; {comment}" if comment else "")
        run.agent_team = team
    decision = Decision(
        run_id=run.id,
        proposal_id=proposal.id,
        action=DecisionAction.replan,
        actor=actor,
        comment=note,
        proposed_code=proposal.reward_code,
        proposed_cell=proposal.curriculum_cell,
    )
    session.add(decision)
    events.record(session, run.id, "decision", {"proposal_id": proposal.id, "action": "replan", "actor": actor})
    return decision


def failure_streak(session: Session, run: Run) -> int:
    """Failed rounds in a row at the run's stage since a person last re-planned one."""
    streak = 0
    for proposal in session.exec(
        select(Proposal).where(Proposal.run_id == run.id).order_by(col(Proposal.id).desc())
    ).all():
        if proposal.status != ProposalStatus.failed or proposal.stage_index != run.stages_done:
            break
        streak += 1
        replans = session.exec(
            select(Decision).where(Decision.proposal_id == proposal.id, Decision.action == DecisionAction.replan)
        ).all()
        if any(d.actor != AUTO for d in replans):
            break
    return streak


def after_failure(session: Session, run: Run, proposal: Proposal) -> float | None:
    """What a run does after a failed round: None = wait for a person (manual review), else the backoff in s
    before the run re-plans by itself. A run without a person pauses with the reason after the limit."""
    if run.approval_mode == ApprovalMode.manual:
        set_state(session, run, RunState.awaiting_review, error=proposal.error)
        return None
    settings = RetrySettings()
    streak = failure_streak(session, run)
    if streak >= settings.replan_max_rounds:
        reason = (
            f"the agents' replies stayed invalid in {streak} planning rounds in a row for stage {run.stages_done} "
            f"(limit LEARNINGFLOW_REPLAN_MAX_ROUNDS={settings.replan_max_rounds}); last error: {proposal.error}. "
            f"Resume to plan again, or act on proposal {proposal.id}: write the reward by hand or continue with "
            "the active reward"
        )
        set_state(session, run, RunState.paused, error=reason)
        return None
    delay = min(settings.replan_backoff_s * 2 ** (streak - 1), 10 * settings.replan_backoff_s)
    record_replan(
        session,
        run,
        proposal,
        AUTO,
        f"failed round {streak} of {settings.replan_max_rounds}; re-planning in {delay:g} s",
    )
    set_state(session, run, RunState.planning, error=f"planning again in {delay:g} s after: {proposal.error}")
    return delay
