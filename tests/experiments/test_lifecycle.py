"""An experiment's life in-process on the embedded store: created in one transaction, its finished runs found
and evaluated by the recovery sweep when the worker that finished them died before queueing the evaluation."""

from __future__ import annotations

from learningflow import runs
from learningflow.cli.train import LocalDispatcher
from learningflow.experiments.lifecycle import control_experiment, create_experiment, due_for_evaluation, evaluate_due
from learningflow.schemas import ExperimentCreate
from learningflow.store.db import session_scope
from learningflow.store.models import Experiment, Run
from sqlmodel import select

from tests.support.dispatch import RecordingDispatcher

SPEC = {"scenarios": ["merging"], "methods": ["vanilla"], "seeds": [4, 9], "total_episodes": 2, "stage_episodes": 2}


def test_runs_are_created_together_and_a_finished_run_is_evaluated_by_the_sweep(data_dir):
    recorder = RecordingDispatcher()
    experiment = create_experiment(ExperimentCreate(**SPEC, eval_episodes=1), "tester", recorder)
    with session_scope() as session:
        stored = session.get(Experiment, experiment.id)
        rows = session.exec(select(Run).where(Run.experiment_id == experiment.id).order_by(Run.id)).all()
    assert stored.created_by == "tester" and stored.spec["seeds"] == [4, 9] and stored.spec["eval_seed"] > 2**31
    assert [(r.seed, r.approval_mode, r.state) for r in rows] == [(4, "auto", "planning"), (9, "auto", "planning")]
    assert recorder.sent == [("plan", rows[0].id), ("plan", rows[1].id)]  # queued only after the commit

    local = LocalDispatcher()  # the first run trains to the end in this process; the worker "dies" after it
    runs.plan(rows[0].id, local)
    local.drain()
    assert [rid for rid, _, _ in due_for_evaluation()] == [rows[0].id]  # done, never evaluated
    assert evaluate_due() == [rows[0].id]  # the sweep's call: fanned out to the (filesystem) broker
    with session_scope() as session:
        assert session.get(Run, rows[0].id).state == "evaluating"
    assert evaluate_due() == [] and due_for_evaluation() == []  # already on its way: not twice

    stopped = control_experiment(experiment.id, "stop", "tester", recorder)
    assert stopped["applied"] == [rows[1].id]  # the run still training; the evaluating one is left alone
