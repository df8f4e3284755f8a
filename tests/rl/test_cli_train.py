"""`learningflow train` headless: a tiny vanilla run to the end, progress + summary, clear errors."""

from __future__ import annotations

from learningflow.cli.main import app
from sqlmodel import select
from typer.testing import CliRunner


def flat(text: str) -> str:
    """Output without rich's box drawing and line wrapping."""
    return " ".join(text.replace("│", " ").split())


def test_train_vanilla_headless(data_dir, monkeypatch):
    monkeypatch.setenv("LEARNINGFLOW_N_ENVS", "1")  # one env in-process: no child start-up in a tiny test
    from learningflow.store.db import session_scope
    from learningflow.store.models import Checkpoint, Episode, Run

    result = CliRunner().invoke(
        app, ["train", "--scenario", "overtaking", "--method", "vanilla", "--episodes", "2", "--stage-episodes", "1"]
    )
    assert result.exit_code == 0, result.output
    assert "episodes" in result.output and "ETA" in result.output
    assert "run 1 done: 2 episodes in 2 stages" in result.output
    assert "all episodes:" in result.output and "S " in result.output
    with session_scope() as s:
        run = s.get(Run, 1)
        assert (run.method, run.state, run.approval_mode) == ("vanilla", "done", "auto")
        assert len(s.exec(select(Episode)).all()) == 2
        last = s.exec(select(Checkpoint).where(Checkpoint.stage_index == 1)).one()
        assert f"final checkpoint: {last.path}" in result.output.replace("\n", "")
    # the run's latest checkpoint is the default of `eval --run-id`, and the matrix is kept with the run
    evaluated = CliRunner().invoke(
        app, ["eval", "--run-id", "1", "-n", "1", "-s", "overtaking", "-d", "empty", "--controller", "highway"]
    )
    assert evaluated.exit_code == 0, evaluated.output
    assert "stored as evaluation 1 of run 1" in evaluated.output


def test_train_chooses_its_final_policy_on_validation_seeds(data_dir, monkeypatch):
    monkeypatch.setenv("LEARNINGFLOW_N_ENVS", "1")
    from learningflow.store.db import session_scope
    from learningflow.store.models import Checkpoint

    args = ["train", "--scenario", "overtaking", "--method", "vanilla", "--episodes", "3", "--stage-episodes", "1"]
    result = CliRunner().invoke(app, [*args, "--select-last", "2", "--validation-episodes", "1"])
    assert result.exit_code == 0, result.output
    text = flat(result.output)
    assert "validating the last 2 checkpoints" in text and "chosen by best validation success of the last 2" in text
    with session_scope() as s:
        validated = {c.stage_index: c.validation for c in s.exec(select(Checkpoint)).all()}
    assert validated[0] is None and validated[1]["episodes"] == validated[2]["episodes"] == 1  # only the last 2
    best = max((2, 1), key=lambda k: validated[k]["success"])  # ties go to the later checkpoint
    assert f"run{1}/stage{best}.zip" in text.replace(" ", "")
    evaluated = CliRunner().invoke(app, ["eval", "--run-id", "1", "-n", "1", "-d", "empty", "--controller", "highway"])
    assert evaluated.exit_code == 0 and f"stage{best}.zip" in flat(evaluated.output).replace(" ", "")


def test_train_bad_options_are_clear(data_dir):
    runner = CliRunner()
    bad_method = runner.invoke(app, ["train", "--method", "eureka", "--episodes", "1"])
    assert bad_method.exit_code == 2 and "valid: vanilla, learningflow" in flat(bad_method.output)
    bad_budget = runner.invoke(
        app, ["train", "--method", "autoreward_iter5", "--episodes", "3", "--stage-episodes", "1"]
    )
    assert bad_budget.exit_code == 2 and "needs at least 6 stages" in flat(bad_budget.output)
    bad_scenario = runner.invoke(app, ["train", "--scenario", "highway", "--episodes", "1"])
    assert bad_scenario.exit_code == 2 and "valid scenarios: merging, overtaking" in flat(bad_scenario.output)
    too_long = runner.invoke(app, ["train", "--episodes", "5", "--stage-episodes", "10"])  # the API refuses it too
    assert too_long.exit_code == 2 and "longer than the whole budget (--episodes 5)" in flat(too_long.output)
    assert "--stage-episodes" in flat(too_long.output)


def test_eval_names_the_option_to_fix(data_dir, tmp_path):
    from learningflow import runs
    from learningflow.schemas import RunCreate

    from tests.support.dispatch import RecordingDispatcher

    runner = CliRunner()
    ultra = runner.invoke(app, ["eval", str(tmp_path / "none.zip"), "-d", "ultra"])
    assert (
        ultra.exit_code == 2 and "--density" in ultra.output and "valid: empty, low, medium, high" in flat(ultra.output)
    )
    assert "pydantic" not in ultra.output
    run = runs.create_run(RunCreate(total_episodes=2, stage_episodes=1), RecordingDispatcher())
    untrained = runner.invoke(app, ["eval", "--run-id", str(run.id)])
    assert untrained.exit_code == 2 and f"run {run.id} has no checkpoint yet" in flat(untrained.output)


def test_help_explains_every_option():
    out = CliRunner().invoke(app, ["train", "--help"], env={"COLUMNS": "200"}).output
    for option in (
        "--scenario",
        "--method",
        "--algorithm",
        "--episodes",
        "--stage-episodes",
        "--seed",
        "--team",
        "--window",
    ):
        assert option in out
    assert "autoreward_iter5" in out and "N_C=100" in out
