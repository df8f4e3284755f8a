"""Pause, resume and stop: at once while the run waits for a person, else at the next stage boundary."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from sqlmodel import Session

from learningflow import events
from learningflow.runs.dispatch import Dispatcher
from learningflow.runs.errors import Conflict, WorkflowError, get_run
from learningflow.runs.recovery import AUTO, record_replan
from learningflow.runs.review import approve
from learningflow.runs.state import (
    TERMINAL_STATES,
    WAITING,
    needs_person,
    open_failure,
    pending_for_now,
    set_state,
    stop,
)
from learningflow.store.db import session_scope
from learningflow.store.models import ControlAction, Run, RunControl, RunState


@dataclass
class FollowUp:
    """Work a control makes due once its transaction has committed."""

    replan: bool = False
    approve_proposal: int | None = None  # a pending proposal the run's policy approves by itself


def _pause(session: Session, run: Run, actor: str) -> FollowUp:
    if run.state == RunState.paused or run.control == RunControl.pause:
        raise Conflict(f"run {run.id} is already paused (or pausing at the next stage boundary)")
    if run.state in WAITING:
        set_state(session, run, RunState.paused, run.error)
    else:
        run.control = RunControl.pause
    return FollowUp()


def _stop(session: Session, run: Run, actor: str) -> FollowUp:
    if run.state in WAITING:
        stop(session, run)
    else:
        run.control = RunControl.stop
    return FollowUp()


def _resume(session: Session, run: Run, actor: str) -> FollowUp:
    if run.state != RunState.paused and run.control != RunControl.pause:
        raise Conflict(f"run {run.id} is {run.state}, not paused; nothing to resume")
    run.control = RunControl.none
    if run.state != RunState.paused:  # a pause requested during training is simply withdrawn
        return FollowUp()
    pending = pending_for_now(session, run)
    if pending is None:
        if failed := open_failure(session, run):  # resuming a run paused after failed rounds plans again
            record_replan(session, run, failed, actor, "resumed")
        set_state(session, run, RunState.planning)
        return FollowUp(replan=True)
    set_state(session, run, RunState.awaiting_review, run.error)
    return FollowUp(approve_proposal=None if needs_person(run, pending) else pending.id)


CONTROLS: dict[ControlAction, Callable[[Session, Run, str], FollowUp]] = {
    ControlAction.pause: _pause,
    ControlAction.stop: _stop,
    ControlAction.resume: _resume,
}


def control_run(run_id: int, action: str, actor: str, dispatcher: Dispatcher) -> Run:
    """Apply a person's control to a living run and record it in the audit trail."""
    try:
        handler = CONTROLS[ControlAction(action)]
    except ValueError:
        raise WorkflowError(f"unknown action {action!r}; use pause, resume or stop") from None
    with session_scope() as session:
        run = get_run(session, run_id)
        if run.state in TERMINAL_STATES:
            raise Conflict(f"run {run_id} is {run.state}; it cannot be paused, resumed or stopped")
        follow = handler(session, run, actor)
        session.add(run)
        events.record(session, run.id, "control", {"action": action, "actor": actor, "requested": run.control})
        set_state(session, run, RunState(run.state), run.error)
    events.announce(run_id)
    if follow.replan:
        dispatcher.plan(run_id)
    if follow.approve_proposal:
        approve(follow.approve_proposal, actor=AUTO, dispatcher=dispatcher)
    return run
