"""An experiment's life: create every run of its grid in one transaction, pause / resume / stop them as a whole,
and evaluate each run's policy at every budget once it is done (on the experiment's fixed evaluation seeds)."""

from __future__ import annotations

import logging

from sqlmodel import col, select

from learningflow import evaluations, events, runs
from learningflow.queue import fan_out_evaluation
from learningflow.runs.planning import new_run
from learningflow.schemas import ExperimentCreate
from learningflow.store.db import session_scope
from learningflow.store.models import Evaluation, Experiment, Run, RunState

log = logging.getLogger(__name__)

FINISHED_TRAINING = frozenset({*runs.TERMINAL_STATES, RunState.evaluating})  # controls no longer apply


def create_experiment(spec: ExperimentCreate, actor: str, dispatcher: runs.Dispatcher) -> Experiment:
    """Store the experiment and all its runs in one transaction (nothing half-way), then queue every run."""
    requests = spec.run_requests()  # every one was accepted when the spec was validated
    with session_scope() as session:
        experiment = Experiment(name=spec.title, created_by=actor, spec=spec.model_dump(mode="json"))
        session.add(experiment)
        session.flush()
        run_ids = [new_run(session, data, experiment.id).id for data in requests]
    for run_id in run_ids:
        events.announce(run_id)
        dispatcher.plan(run_id)
    return experiment


def get_experiment(session, experiment_id: int) -> Experiment:
    return runs.get_row(session, Experiment, experiment_id, "experiment")


def control_experiment(experiment_id: int, action: str, actor: str, dispatcher: runs.Dispatcher) -> dict:
    """Apply pause / resume / stop to every run still training; says which runs it reached and which it skipped."""
    with session_scope() as session:
        get_experiment(session, experiment_id)
        living = session.exec(
            select(Run.id).where(Run.experiment_id == experiment_id, col(Run.state).not_in(list(FINISHED_TRAINING)))
        ).all()
    applied, skipped = [], []
    for run_id in living:
        try:
            runs.control_run(run_id, action, actor, dispatcher)
            applied.append(run_id)
        except runs.Conflict as exc:  # already paused, not paused, or finished meanwhile
            skipped.append({"run_id": run_id, "reason": str(exc)})
    if not applied and not skipped:
        raise runs.Conflict(f"experiment {experiment_id} has no run still training: nothing to {action}")
    return {"experiment_id": experiment_id, "action": action, "applied": applied, "skipped": skipped}


def due_for_evaluation(run_id: int | None = None) -> list[tuple[int, str, dict, list[int]]]:
    """Experiment runs that finished training without trouble with budgets not evaluated yet: (run id, scenario,
    experiment spec, the budgets missing)."""
    with session_scope() as session:
        query = (
            select(Run.id, Run.scenario, Run.total_episodes, Experiment.spec)
            .join(Experiment, col(Experiment.id) == col(Run.experiment_id))
            .where(col(Run.state) == RunState.done, col(Run.error) == "")  # a failed evaluation keeps its reason
        )
        if run_id is not None:
            query = query.where(col(Run.id) == run_id)
        rows = session.exec(query).all()
        done: dict[int, set] = {}
        if rows:
            evaluated = select(Evaluation.run_id, Evaluation.budget).where(
                col(Evaluation.run_id).in_([r[0] for r in rows])
            )
            for rid, budget in session.exec(evaluated).all():
                done.setdefault(rid, set()).add(budget)
    due = []
    for rid, scenario, total, spec in rows:
        if "budgets" in spec:
            missing = [b for b in spec["budgets"] if b not in done.get(rid, set())]
        else:  # stored before budgets: its one evaluation (of the final checkpoint) is the total's
            missing = [] if rid in done else [total]
        if missing:
            due.append((rid, scenario, spec, missing))
    return due


def evaluate_due(run_id: int | None = None) -> list[int]:
    """Fan out the evaluation of every due experiment run (or of this one): its own scenario, the experiment's
    episodes per cell and evaluation seeds, the policy of each budget missing. Safe to call from several workers:
    a run already evaluating is skipped."""
    started = []
    for rid, scenario, spec, budgets in due_for_evaluation(run_id):
        try:
            plan = evaluations.start(rid, spec["eval_episodes"], [scenario], spec["eval_seed"], budgets=budgets)
        except runs.Conflict:
            continue  # another worker started it a moment ago
        except runs.WorkflowError as exc:  # e.g. a budget with no checkpoint: say so once, the sweep goes on
            evaluations.put_back(rid, RunState.done, error=f"evaluation: {exc}")
            continue
        try:
            fan_out_evaluation(plan)
        except Exception as exc:  # broker away: put the run back; the next sweep tries again
            evaluations.put_back(rid, plan.previous_state)
            log.warning("could not queue the evaluation of run %s: %s", rid, exc)
            continue
        started.append(rid)
    return started
