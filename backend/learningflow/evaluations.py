"""Evaluation of a run's latest checkpoint as the S/C/TO matrix, fanned out one task per cell.

`start` validates and moves the run to `evaluating`; the caller fans the cell jobs out (a Celery
chord across workers); `finish` stores the matrix and `fail` records why it could not be made.
Either way the run returns to the state it had before, so a person can act on it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from sqlmodel import select

from learningflow import events
from learningflow.rl.evaluation import EVAL_SEED_BASE, matrix_jobs
from learningflow.runs import Conflict, WorkflowError, get_run, set_state
from learningflow.sim.scenarios import SCENARIOS, get_scenario
from learningflow.store.db import session_scope
from learningflow.store.models import Checkpoint, Evaluation, RunState

EVALUABLE = {RunState.done, RunState.stopped, RunState.paused, RunState.awaiting_review}


@dataclass
class EvaluationPlan:
    run_id: int
    previous_state: str
    checkpoint: str
    jobs: list[dict]


def start(
    run_id: int, episodes_per_cell: int, scenarios: list[str] | None = None, seed_base: int = EVAL_SEED_BASE
) -> EvaluationPlan:
    """Check the run can be evaluated now and mark it `evaluating`; returns the cell jobs to fan out."""
    try:
        for name in scenarios or []:
            get_scenario(name)
    except ValueError as exc:
        raise WorkflowError(str(exc)) from None
    with session_scope() as session:
        run = get_run(session, run_id)
        if run.state not in EVALUABLE:
            raise Conflict(
                f"run {run_id} is {run.state}; evaluate it when it is one of: {', '.join(sorted(EVALUABLE))}"
            )
        latest = session.exec(
            select(Checkpoint).where(Checkpoint.run_id == run_id).order_by(Checkpoint.stage_index.desc())
        ).first()
        if latest is None:
            raise WorkflowError(f"run {run_id} has no checkpoint yet: train at least one stage first")
        try:
            jobs = matrix_jobs(latest.path, scenarios or list(SCENARIOS), None, episodes_per_cell, seed_base=seed_base)
        except ValueError as exc:
            raise WorkflowError(str(exc)) from None
        plan = EvaluationPlan(run_id, run.state, latest.path, jobs)
        set_state(session, run, RunState.evaluating)
    events.announce(run_id)
    return plan


def finish(run_id: int, previous_state: str, checkpoint: str, cells: list[dict]) -> int:
    """Store the matrix with the run and put the run back; returns the evaluation id."""
    from learningflow.rl.checkpoint import read_checkpoint

    algorithm = read_checkpoint(Path(checkpoint)).state.algorithm
    with session_scope() as session:
        run = get_run(session, run_id)
        row = Evaluation(
            run_id=run_id,
            checkpoint=checkpoint,
            algorithm=algorithm,
            episodes_per_cell=cells[0]["episodes"] if cells else 0,
            cells=cells,
            seconds=max((c["seconds"] for c in cells), default=0.0),
        )
        session.add(row)
        session.flush()
        events.record(session, run_id, "evaluation", {"evaluation_id": row.id})
        set_state(session, run, RunState(previous_state))
        evaluation_id = row.id
    events.announce(run_id)
    return evaluation_id


def fail(run_id: int, previous_state: str, reason: str) -> None:
    """A cell failed: the run goes back to where it was, with the reason shown."""
    put_back(run_id, previous_state, error=f"evaluation failed: {reason}")


def put_back(run_id: int, previous_state: str, error: str = "") -> None:
    """The run leaves `evaluating` for the state it had before (with `error` shown, if any)."""
    with session_scope() as session:
        run = get_run(session, run_id)
        set_state(session, run, RunState(previous_state), error=error)
    events.announce(run_id)
