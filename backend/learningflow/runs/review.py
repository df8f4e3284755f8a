"""A person's (or the auto-approver's) decision on a proposal: approve (with edits of the reward, the cell,
the eps), reject; each with structured feedback the agents act on."""

from __future__ import annotations

from sqlalchemy import update
from sqlmodel import Session, col

from learningflow import events
from learningflow.reward import check_edit, code_hash, unified_diff
from learningflow.reward.components import component_names
from learningflow.runs.dispatch import Dispatcher
from learningflow.runs.errors import Conflict, Invalid, RejectedEdit, get_row, get_run
from learningflow.runs.state import (
    TERMINAL_STATES,
    needs_person,
    open_failure,
    pending_for_now,
    set_state,
)
from learningflow.schemas import Approve, Feedback, Reject
from learningflow.sim.curriculum import all_cell_keys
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
    """Move an open proposal to its decided status atomically, or raise a clear 404/409.

    Open means pending for the stage the run waits at, or the run's latest failed round (`open_failure`)."""
    proposal = get_row(session, Proposal, proposal_id, "proposal")
    run = get_run(session, proposal.run_id)
    if proposal.status == ProposalStatus.failed:
        if (open_round := open_failure(session, run)) is None or open_round.id != proposal.id:
            raise Conflict(
                f"proposal {proposal_id} failed and the run has moved on since (run {run.id} is "
                f"{run.state.replace('_', ' ')}); only the latest failed round of the stage the run waits at "
                "can be re-planned or approved with your own reward"
            )
    else:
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
        .where(col(Proposal.id) == proposal_id, col(Proposal.status) == proposal.status)
        .values(status=new_status)
    )
    if claimed.rowcount != 1:
        raise Conflict(f"proposal {proposal_id} was decided by someone else a moment ago")
    session.refresh(proposal)
    return proposal, run


def _final_choice(proposal: Proposal, run: Run, choice: Approve, edited: bool) -> tuple[str, str]:
    """The reward code and cell the stage trains on; a failed round must get from the reviewer what it lacks."""
    if edited:
        code = choice.reward_code
    elif choice.keep_active_reward:
        code = run.active_reward_code
    elif proposal.reward_code.strip():
        code = proposal.reward_code
    else:
        raise Invalid(
            f"proposal {proposal.id} failed before it had a valid reward ({proposal.error or 'no reward'}); "
            "approve it with your own reward_code, or with keep_active_reward: true to train on the active reward",
            "reward_code",
        )
    cell = choice.curriculum_cell or proposal.curriculum_cell
    if not cell:
        raise Invalid(
            f"proposal {proposal.id} failed before it chose a curriculum cell; approve it with curriculum_cell "
            f"(one of {', '.join(all_cell_keys())})",
            "curriculum_cell",
        )
    return code, cell


def approve(proposal_id: int, actor: str, dispatcher: Dispatcher, choice: Approve | None = None) -> Stage:
    """Approve, with the reviewer's changes if any: record the decision, activate the reward, queue training.

    Edited code passes the full check (`reward.check_edit`) first; a failing edit raises RejectedEdit and
    leaves the proposal open. A failed round is approved only with the reward (and cell) it lacks."""
    choice = choice or Approve()
    edited = choice.reward_code is not None and choice.reward_code.strip() != ""
    with session_scope() as session:  # refuse an incomplete approval before the slow check of an edit
        proposal = get_row(session, Proposal, proposal_id, "proposal")
        run = get_run(session, proposal.run_id)
        feedback_problem(run, proposal, choice.feedback)
        _final_choice(proposal, run, choice, edited)
        scenario = run.scenario
    if edited:
        check = check_edit(choice.reward_code, scenario)
        if not check.ok:
            raise RejectedEdit(check)
    with session_scope() as session:
        proposal, run = claim_pending(session, proposal_id, ProposalStatus.approved)
        final, cell = _final_choice(proposal, run, choice, edited)
        changed = final != proposal.reward_code or cell != proposal.curriculum_cell or choice.eps is not None
        session.add(
            Decision(
                run_id=run.id,
                proposal_id=proposal.id,
                action=DecisionAction.edit_approve if changed else DecisionAction.approve,
                actor=actor,
                comment=choice.comment,
                code_hash=code_hash(final),
                proposed_code=proposal.reward_code,
                final_code=final,
                diff=unified_diff(proposal.reward_code, final, "proposed", "final"),
                proposed_cell=proposal.curriculum_cell,
                final_cell=cell,
                eps=choice.eps,
                feedback=choice.feedback.model_dump(exclude_defaults=True),
            )
        )
        stage = Stage(run_id=run.id, index=run.stages_done, proposal_id=proposal.id, heartbeat_at=utcnow())
        session.add(stage)
        run.active_reward_code = final
        run.active_cell = cell
        events.record(session, run.id, "decision", {"proposal_id": proposal.id, "action": "approve", "actor": actor})
        set_state(session, run, RunState.training)
    events.announce(run.id)
    dispatcher.train(run.id, stage.index)
    return stage


def reject(proposal_id: int, actor: str, body: Reject, dispatcher: Dispatcher) -> Decision:
    """Reject with a comment and/or structured feedback; the agents re-plan with both in their prompts."""
    with session_scope() as session:
        proposal = get_row(session, Proposal, proposal_id, "proposal")
        feedback_problem(get_run(session, proposal.run_id), proposal, body.feedback)
        proposal, run = claim_pending(session, proposal_id, ProposalStatus.rejected)
        decision = Decision(
            run_id=run.id,
            proposal_id=proposal.id,
            action=DecisionAction.reject,
            actor=actor,
            comment=body.comment,
            code_hash=code_hash(proposal.reward_code),
            proposed_code=proposal.reward_code,
            proposed_cell=proposal.curriculum_cell,
            feedback=body.feedback.model_dump(exclude_defaults=True),
        )
        session.add(decision)
        events.record(session, run.id, "decision", {"proposal_id": proposal.id, "action": "reject", "actor": actor})
        set_state(session, run, RunState.planning)
    events.announce(run.id)
    dispatcher.plan(run.id)
    return decision


def feedback_problem(run: Run, proposal: Proposal, feedback: Feedback) -> None:
    """Refuse feedback on reward components neither the active nor the proposed reward has (422 naming them)."""
    known = list(dict.fromkeys(component_names(run.active_reward_code) + component_names(proposal.reward_code)))
    unknown = sorted(set(feedback.components) - set(known))
    if unknown:
        raise Invalid(
            f"unknown component(s) {', '.join(map(repr, unknown))}; the rewards' "
            f"components: {', '.join(known) or 'none found'}",
            "feedback.components",
        )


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
