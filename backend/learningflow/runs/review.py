"""A person's (or the auto-approver's) decision on a proposal: approve, approve an edit, reject."""

from __future__ import annotations

from sqlalchemy import update
from sqlmodel import Session, col

from learningflow import events
from learningflow.reward import check_edit, code_hash, unified_diff
from learningflow.runs.dispatch import Dispatcher
from learningflow.runs.errors import Conflict, RejectedEdit, get_row, get_run
from learningflow.runs.state import TERMINAL_STATES, needs_person, pending_for_now, set_state
from learningflow.store.db import session_scope
from learningflow.store.models import (
    ApprovalMode,
    Decision,
    DecisionAction,
    Proposal,
    ProposalStatus,
    Run,
    RunState,
    Stage,
    utcnow,
)


def claim_pending(session: Session, proposal_id: int, new_status: ProposalStatus) -> tuple[Proposal, Run]:
    """Move a pending proposal to its decided status atomically, or raise a clear 404/409."""
    proposal = get_row(session, Proposal, proposal_id, "proposal")
    run = get_run(session, proposal.run_id)
    if proposal.status == ProposalStatus.pending and (
        proposal.stage_index != run.stages_done or run.state in TERMINAL_STATES
    ):
        proposal.status = ProposalStatus.stale
        session.add(proposal)
    if proposal.status == ProposalStatus.pending and run.state == RunState.paused:
        raise Conflict(f"run {run.id} is paused; resume it before deciding proposal {proposal_id}")
    if proposal.status != ProposalStatus.pending:
        raise Conflict(
            f"proposal {proposal_id} is {proposal.status}, not pending; only a pending proposal can be decided"
        )
    claimed = session.exec(
        update(Proposal)
        .where(col(Proposal.id) == proposal_id, col(Proposal.status) == ProposalStatus.pending)
        .values(status=new_status)
    )
    if claimed.rowcount != 1:
        raise Conflict(f"proposal {proposal_id} was decided by someone else a moment ago")
    session.refresh(proposal)
    return proposal, run


def approve(
    proposal_id: int, actor: str, dispatcher: Dispatcher, reward_code: str | None = None, comment: str = ""
) -> Stage:
    """Approve (optionally with edited code): record the decision, activate the reward, queue training.

    Edited code passes the full check (`reward.check_edit`) first; a failing edit raises RejectedEdit and
    leaves the proposal pending."""
    edited = reward_code is not None and reward_code.strip() != ""
    if edited:
        with session_scope() as session:
            proposal = get_row(session, Proposal, proposal_id, "proposal")
            scenario = get_run(session, proposal.run_id).scenario
        check = check_edit(reward_code, scenario)
        if not check.ok:
            raise RejectedEdit(check)
    with session_scope() as session:
        proposal, run = claim_pending(session, proposal_id, ProposalStatus.approved)
        final = reward_code if edited else proposal.reward_code
        session.add(
            Decision(
                run_id=run.id,
                proposal_id=proposal.id,
                action=DecisionAction.edit_approve if edited else DecisionAction.approve,
                actor=actor,
                comment=comment,
                code_hash=code_hash(final),
                proposed_code=proposal.reward_code,
                final_code=final,
                diff=unified_diff(proposal.reward_code, final, "proposed", "final"),
            )
        )
        stage = Stage(run_id=run.id, index=run.stages_done, proposal_id=proposal.id, heartbeat_at=utcnow())
        session.add(stage)
        run.active_reward_code = final
        run.active_cell = proposal.curriculum_cell
        events.record(session, run.id, "decision", {"proposal_id": proposal.id, "action": "approve", "actor": actor})
        set_state(session, run, RunState.training)
    events.announce(run.id)
    dispatcher.train(run.id, stage.index)
    return stage


def reject(proposal_id: int, actor: str, comment: str, dispatcher: Dispatcher) -> Decision:
    """Reject with a comment; the agents re-plan with it in their prompts."""
    with session_scope() as session:
        proposal, run = claim_pending(session, proposal_id, ProposalStatus.rejected)
        decision = Decision(
            run_id=run.id,
            proposal_id=proposal.id,
            action=DecisionAction.reject,
            actor=actor,
            comment=comment,
            code_hash=code_hash(proposal.reward_code),
            proposed_code=proposal.reward_code,
        )
        session.add(decision)
        events.record(session, run.id, "decision", {"proposal_id": proposal.id, "action": "reject", "actor": actor})
        set_state(session, run, RunState.planning)
    events.announce(run.id)
    dispatcher.plan(run.id)
    return decision


def set_approval_mode(run_id: int, mode: ApprovalMode, actor: str, dispatcher: Dispatcher) -> Run:
    """Change the approval policy of a living run; a pending proposal the new policy automates is approved."""
    with session_scope() as session:
        run = get_run(session, run_id)
        if run.state in TERMINAL_STATES:
            raise Conflict(f"run {run_id} is {run.state}; the approval policy of an ended run cannot change")
        previous, run.approval_mode = run.approval_mode, mode
        audit = {"action": "policy", "actor": actor, "approval_mode": mode, "previous": previous}
        events.record(session, run.id, "control", audit)
        pending = pending_for_now(session, run) if run.state == RunState.awaiting_review else None
        automate = pending.id if pending is not None and not needs_person(run, pending) else None
        set_state(session, run, RunState(run.state), run.error)
    events.announce(run_id)
    if automate:
        approve(automate, actor="auto", dispatcher=dispatcher)
    return run
