"""A run's state changes, each with the 'state' event the pages follow, and the stage-boundary rule."""

from __future__ import annotations

from sqlalchemy import update
from sqlmodel import Session, col, select

from learningflow import events
from learningflow.reward import code_hash
from learningflow.rl.schedule import RunSchedule
from learningflow.store.db import session_scope
from learningflow.store.models import (
    ApprovalMode,
    Proposal,
    ProposalStatus,
    Run,
    RunControl,
    RunState,
    Stage,
    StageState,
    utcnow,
)

TERMINAL_STATES = frozenset({RunState.done, RunState.failed, RunState.stopped})
WAITING = frozenset({RunState.awaiting_review, RunState.paused})  # no worker holds the run: a person acts at once


def progress(run: Run) -> dict:
    """Where the run stands in its budget, as the pages and the 'state' events show it."""
    return {
        "episodes_done": run.episodes_done,
        "total_episodes": run.total_episodes,
        "stages_done": run.stages_done,
        **RunSchedule.of(run).view(run.stages_done),  # total_stages, current_stage_episodes
    }


def set_state(session: Session, run: Run, state: RunState, error: str = "") -> None:
    """Move `run` to `state` inside the caller's transaction and record the 'state' event the UI follows."""
    run.state = state
    run.error = error
    run.updated_at = utcnow()
    session.add(run)
    live = {"state": state, "error": error, "control": run.control, "approval_mode": run.approval_mode}
    events.record(session, run.id, "state", {**live, **progress(run)})


def stop(session: Session, run: Run) -> None:
    """End the run now; its undecided proposals can no longer be acted on."""
    session.exec(
        update(Proposal)
        .where(col(Proposal.run_id) == run.id, col(Proposal.status) == ProposalStatus.pending)
        .values(status=ProposalStatus.stale)
    )
    run.control = RunControl.none
    set_state(session, run, RunState.stopped)


def at_boundary(session: Session, run: Run, next_state: RunState, error: str = "") -> bool:
    """At a stage boundary (the safe point) honour a requested stop or pause, else move on to `next_state`.

    Returns whether the run moved on (so its follow-up work is due)."""
    if run.control == RunControl.stop:
        stop(session, run)
        return False
    if run.control == RunControl.pause:
        run.control = RunControl.none
        set_state(session, run, RunState.paused, error)
        return False
    set_state(session, run, next_state, error)
    return True


def needs_person(run: Run, proposal: Proposal) -> bool:
    """Whether the run's approval policy leaves this proposal to a person."""
    if run.approval_mode == ApprovalMode.auto:
        return False
    if run.approval_mode == ApprovalMode.auto_curriculum:  # only a changed reward needs review
        return code_hash(proposal.reward_code) != code_hash(run.active_reward_code)
    return True


def pending_for_now(session: Session, run: Run) -> Proposal | None:
    """The undecided proposal for the run's next stage, if any."""
    return session.exec(
        select(Proposal).where(
            Proposal.run_id == run.id,
            Proposal.status == ProposalStatus.pending,
            Proposal.stage_index == run.stages_done,
        )
    ).first()


def open_failure(session: Session, run: Run) -> Proposal | None:
    """The failed round a person can act on (re-plan, hand-write the reward, keep the active one): the run's
    latest proposal, when it failed for the stage the run waits at. A newer proposal supersedes it."""
    if run.state not in WAITING:
        return None
    latest = session.exec(select(Proposal).where(Proposal.run_id == run.id).order_by(col(Proposal.id).desc())).first()
    if latest is None or latest.status != ProposalStatus.failed or latest.stage_index != run.stages_done:
        return None
    return latest


def stage_done(run_id: int, stage_index: int) -> bool:
    """Whether a stage finished training (its checkpoint exists)."""
    with session_scope() as session:
        stage = session.exec(select(Stage).where(Stage.run_id == run_id, Stage.index == stage_index)).first()
        return stage is not None and stage.state == StageState.done
