"""An experiment's life in-process on the embedded store: created in one transaction, its finished runs found
and evaluated by the recovery sweep when the worker that finished them died before queueing the evaluation."""

from __future__ import annotations

import pytest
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
    assert [(d[0], d[3]) for d in due_for_evaluation()] == [(rows[0].id, [2])]  # done, its one budget not evaluated
    assert evaluate_due() == [rows[0].id]  # the sweep's call: fanned out to the (filesystem) broker
    with session_scope() as session:
        assert session.get(Run, rows[0].id).state == "evaluating"
    assert evaluate_due() == [] and due_for_evaluation() == []  # already on its way: not twice

    stopped = control_experiment(experiment.id, "stop", "tester", recorder)
    assert stopped["applied"] == [rows[1].id]  # the run still training; the evaluating one is left alone


def test_each_budget_gets_the_best_of_its_last_checkpoints_on_the_validation_seeds(data_dir):
    """The whole evaluation flow in this process (the worker tasks' bodies): validation, choice, one matrix per
    budget, stored with how its checkpoint was chosen."""
    from dataclasses import asdict

    from learningflow import evaluations
    from learningflow.rl.evaluation import evaluate_cell
    from learningflow.store.models import Checkpoint, Evaluation

    spec = {**SPEC, "seeds": [3], "total_episodes": 6, "budgets": [4], "selection": {"last": 2, "episodes": 1}}
    experiment = create_experiment(ExperimentCreate(**spec, eval_episodes=1), "tester", RecordingDispatcher())
    assert experiment.spec["budgets"] == [4, 6]  # the total is always a budget
    with session_scope() as session:
        (run,) = session.exec(select(Run).where(Run.experiment_id == experiment.id)).all()
    assert run.selection == {"last": 2, "episodes": 1, "seed": experiment.spec["selection"]["seed"]}
    local = LocalDispatcher()
    runs.plan(run.id, local)
    local.drain()  # three stages of two episodes: checkpoints after 2, 4 and 6 episodes

    (due,) = due_for_evaluation()
    plan = evaluations.start(run.id, 1, ["merging"], experiment.spec["eval_seed"], budgets=due[3])
    # budget 4 compares the checkpoints after 2 and 4 episodes, budget 6 those after 4 and 6: three to validate
    assert len(plan.validation) == 3 * 4 and plan.targets == [] and plan.checkpoint == ""
    assert {j["seed"] for j in plan.validation} == {
        experiment.spec["selection"]["seed"] + 100_000 * k for k in range(4)
    }
    cells = [asdict(evaluate_cell(**job)) for job in plan.validation]
    evaluations.record_validation(run.id, plan.validation, cells)
    done = evaluations.complete(plan)
    assert [t["budget"] for t in done.targets] == [4, 6] and len(done.jobs) == 2 * 4
    for target in done.targets:
        record = target["selection"]
        best = max(reversed(record["candidates"]), key=lambda c: c["success"])
        assert record["chosen_stage"] == best["stage_index"] and len(record["candidates"]) == 2
        assert target["checkpoint"].endswith(f"stage{record['chosen_stage']}.zip")
    evaluations.finish(run.id, done.previous_state, done.targets, [asdict(evaluate_cell(**j)) for j in done.jobs])

    with session_scope() as session:
        stored = session.exec(select(Evaluation).where(Evaluation.run_id == run.id)).all()
        validated = session.exec(select(Checkpoint).where(Checkpoint.run_id == run.id)).all()
        assert session.get(Run, run.id).state == "done"
    assert sorted(e.budget for e in stored) == [4, 6] and all(len(e.cells) == 4 for e in stored)
    assert all(c.validation and c.validation["episodes"] == 1 for c in validated)
    assert due_for_evaluation() == []  # every budget evaluated
    final = evaluations.final_checkpoint(run.id)
    assert final is not None and final[1]["chosen_stage"] in (1, 2)


def test_each_checkpoint_keeps_its_numeric_stack_and_the_report_warns_when_runs_differ(data_dir):
    """Every stage stores the package versions and CPU it trained with (in the file and its row); the report says
    which stack trained the experiment, and names the runs of each when there are several."""
    from learningflow.reports.experiment import experiment_data, to_markdown
    from learningflow.rl.checkpoint import read_checkpoint
    from learningflow.rl.provenance import describe, numerics_environment
    from learningflow.store.models import Checkpoint

    experiment = create_experiment(ExperimentCreate(**SPEC, eval_episodes=1), "tester", RecordingDispatcher())
    with session_scope() as session:
        empty = to_markdown(experiment_data(session, experiment.id))
        rows = session.exec(select(Run).where(Run.experiment_id == experiment.id).order_by(Run.id)).all()
    assert "| Trained with | no checkpoint yet |" in empty
    local = LocalDispatcher()
    for row in rows:
        runs.plan(row.id, local)
        local.drain()
    here = numerics_environment()
    with session_scope() as session:
        stored = session.exec(select(Checkpoint).order_by(Checkpoint.run_id)).all()
        assert [c.environment for c in stored] == [here, here]
        assert read_checkpoint(stored[0].path).state.environment == here
        one = to_markdown(experiment_data(session, experiment.id))
        other = {**here, "packages": {**here["packages"], "numpy": "1.26.0"}}
        stored[1].environment = other  # as if the second run had trained on a worker with another numpy
        session.add(stored[1])
    assert f"| Trained with | {describe(here)} (every checkpoint) |" in one
    with session_scope() as session:
        data = experiment_data(session, experiment.id)
        two = to_markdown(data)
    assert [(e["label"], e["runs"]) for e in data["environments"]] == [
        (describe(here), [rows[0].id]),
        (describe(other), [rows[1].id]),
    ]
    assert "2 numeric stacks, so runs trained under different ones do not reproduce each other bit for bit" in two
    assert "numpy 1.26.0, scipy" in two and f"(runs {rows[1].id})" in two


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"budgets": [0]}, "budgets 0 lie outside 2-6"),
        ({"budgets": [1, 9]}, "budgets 1, 9 lie outside 2-6 .a budget needs a checkpoint within it"),
        ({"budgets": [4, 4]}, "budgets must be distinct"),
        ({"selection": {"last": 2, "episodes": 1, "seed": 3_000_000_000}}, "validation seeds of merging/empty"),
        (
            {"selection": {"last": 2, "episodes": 1, "seed": 5}},
            "the run merging vanilla ppo seed 4 would be refused: selection.seed: the validation seeds of "
            "merging/empty .5-5. overlap this run's training seeds .4-3003.; move selection.seed above 3003",
        ),
        ({"selection": {"last": 0}}, "greater than or equal to 1"),
        ({"selection": {"best": 2}}, "Extra inputs are not permitted"),
    ],
)
def test_bad_budgets_and_selections_say_what_to_fix(change, message):
    from pydantic import ValidationError

    with pytest.raises(ValidationError, match=message):
        ExperimentCreate(**{**SPEC, "total_episodes": 6, **change})


def test_an_experiment_is_refused_whole_when_one_of_its_runs_would_be():
    from pydantic import ValidationError

    # the second seed's training seeds reach the validation seeds, the first's do not: the whole grid is refused
    bad = {**SPEC, "seeds": [4, 9_500], "selection": {"last": 6, "seed": 10_000, "episodes": 30}}
    with pytest.raises(ValidationError, match="the run merging vanilla ppo seed 9500 would be refused: selection.seed"):
        ExperimentCreate(**bad)
    ExperimentCreate(**{**bad, "seeds": [4]})
    runs = ExperimentCreate(**{**SPEC, "methods": ["vanilla", "learningflow"], "review": "manual"}).run_requests()
    assert [(r.method, r.seed, r.approval_mode) for r in runs] == [
        ("vanilla", 4, "auto"),
        ("vanilla", 9, "auto"),
        ("learningflow", 4, "manual"),
        ("learningflow", 9, "manual"),
    ]  # scenario-major, seeds innermost; a person reviews only what agents propose


def test_default_budgets_are_the_papers_below_the_total():
    assert ExperimentCreate(**{**SPEC, "total_episodes": 1500}).budgets == [500, 1000, 1500]
    assert ExperimentCreate(**{**SPEC, "total_episodes": 1500, "stage_episodes": 600}).budgets == [1000, 1500]
    assert ExperimentCreate(**{**SPEC, "total_episodes": 2000}).budgets == [500, 1000, 2000]
    assert ExperimentCreate(**{**SPEC, "total_episodes": 300}).budgets == [300]


def test_a_run_whose_validation_seeds_overlap_its_training_seeds_is_refused():
    from learningflow.schemas import RunCreate
    from pydantic import ValidationError

    with pytest.raises(ValidationError, match="selection.seed: the validation seeds .* overlap this run's training"):
        RunCreate(seed=10, total_episodes=200, stage_episodes=100, selection={"last": 2, "seed": 500})
    # only its own scenario's validation cells count: seeds 400,500-402,499 hold overtaking/empty's (401,000-...)
    # and none of merging's (1,000-..., 101,000-..., every 100,000 seeds a cell)
    near = {"seed": 400_500, "total_episodes": 200, "stage_episodes": 100, "selection": {"last": 2, "seed": 1_000}}
    assert RunCreate(scenario="merging", **near).selection.seed == 1_000
    with pytest.raises(ValidationError, match=r"validation seeds of overtaking/empty \(401000-"):
        RunCreate(scenario="overtaking", **near)
    assert RunCreate(selection={"last": 2}).selection.seed > 2**31  # the default lies far above every training seed


def test_a_run_trains_every_stage_with_the_environment_processes_it_was_created_with(data_dir, monkeypatch):
    """The number is part of the learner (PPO's rollout is n_steps x n_envs): a worker with another default does
    not change it, and an experiment's runs all get the spec's."""
    import io

    from learningflow.rl.checkpoint import read_checkpoint
    from learningflow.store.models import Checkpoint
    from stable_baselines3 import PPO

    monkeypatch.setenv("LEARNINGFLOW_N_ENVS", "1")  # the machine that creates the experiment
    experiment = create_experiment(ExperimentCreate(**SPEC, eval_episodes=1), "tester", RecordingDispatcher())
    assert experiment.spec["n_envs"] == 1
    with session_scope() as session:
        rows = session.exec(select(Run).where(Run.experiment_id == experiment.id).order_by(Run.id)).all()
    assert [r.n_envs for r in rows] == [1, 1]
    monkeypatch.setenv("LEARNINGFLOW_N_ENVS", "2")  # a worker with two cores to spare trains it
    local = LocalDispatcher()
    runs.plan(rows[0].id, local)
    local.drain()
    with session_scope() as session:
        (stored,) = session.exec(select(Checkpoint).where(Checkpoint.run_id == rows[0].id)).all()
    assert PPO.load(io.BytesIO(read_checkpoint(stored.path).model), device="cpu").n_envs == 1
