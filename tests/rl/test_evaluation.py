"""S/C/TO matrix: counts add up per cell, deterministic, seeds apart from training, CLI table and storage."""

from __future__ import annotations

import json

import pytest
from learningflow.rl.evaluation import EVAL_SEED_BASE, cell_seed, evaluate_cell, evaluate_matrix
from learningflow.rl.trainer import train_stage
from typer.testing import CliRunner

from tests.rl.helpers import FAST_ENV, spec


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory):
    out = tmp_path_factory.mktemp("eval") / "stage0.zip"
    return train_stage(spec(out, episodes=2), lambda b: None).checkpoint


def test_counts_add_up_to_100_percent_per_cell(checkpoint):
    matrix = evaluate_matrix(checkpoint, ["overtaking", "merging"], ["empty"], episodes=3, env_config=FAST_ENV)
    assert [(c.scenario, c.density) for c in matrix.cells] == [("overtaking", "empty"), ("merging", "empty")]
    for c in matrix.cells:
        assert c.success + c.collision + c.timeout == c.episodes == 3
        assert sum(c.percent(o) for o in ("success", "collision", "timeout")) == pytest.approx(100.0)
    assert matrix.episodes_per_second > 0


def test_deterministic_and_seeded_apart_from_training(checkpoint):
    a = evaluate_cell(str(checkpoint), "overtaking", "high", 2, cell_seed("overtaking", "high"), FAST_ENV)
    b = evaluate_cell(str(checkpoint), "overtaking", "high", 2, cell_seed("overtaking", "high"), FAST_ENV)
    assert (a.success, a.collision, a.timeout) == (b.success, b.collision, b.timeout)
    seeds = {cell_seed(s, d) for s in ("merging", "overtaking") for d in ("empty", "low", "medium", "high")}
    assert len(seeds) == 8 and min(seeds) >= EVAL_SEED_BASE > 2**31 + 10**6


def test_unknown_density_is_a_clear_error(checkpoint):
    with pytest.raises(ValueError, match="density"):
        evaluate_matrix(checkpoint, ["merging"], ["crowded"], episodes=1, env_config=FAST_ENV)


def test_cli_prints_paper_table_and_stores_it_with_the_run(data_dir, checkpoint):
    from learningflow.cli.main import app
    from learningflow.store.db import session_scope
    from learningflow.store.models import Evaluation, Run
    from sqlmodel import select

    with session_scope() as s:
        run = Run(name="r", scenario="overtaking", total_episodes=2, stage_episodes=1)
        s.add(run)
        s.flush()
        run_id = run.id
    args = [
        "eval",
        str(checkpoint),
        "-n",
        "1",
        "-s",
        "overtaking",
        "-d",
        "empty",
        "-d",
        "low",
        "--processes",
        "1",
        "--controller",
        "highway",
        "--run-id",
        str(run_id),
        "--json",
    ]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    assert "Empty" in result.output and "Low Density" in result.output and "TO(%)" in result.output
    assert "Overtaking" in result.output
    payload = json.loads(result.output.strip().splitlines()[-1])
    assert [c["episodes"] for c in payload["cells"]] == [1, 1]
    with session_scope() as s:
        stored = s.exec(select(Evaluation).where(Evaluation.run_id == run_id)).one()
        assert stored.cells == payload["cells"] and stored.episodes_per_cell == 1


def test_cli_bad_checkpoint_and_unknown_run(data_dir, tmp_path, checkpoint):
    from learningflow.cli.main import app

    missing = CliRunner().invoke(app, ["eval", str(tmp_path / "nope.zip"), "-n", "1"])
    assert missing.exit_code == 2 and "is missing" in missing.output
    bad = tmp_path / "bad.zip"
    bad.write_bytes(b"junk")
    corrupt = CliRunner().invoke(app, ["eval", str(bad), "-n", "1"])
    assert corrupt.exit_code == 2 and "cannot be read" in corrupt.output
    no_run = CliRunner().invoke(app, ["eval", str(checkpoint), "-n", "1", "--run-id", "999"])
    assert no_run.exit_code == 2 and "run 999 does not exist" in no_run.output


@pytest.mark.parametrize(
    ("action", "outcome"),
    [("3,0,1", "timeout"), ("3,2,1", "success")],  # standing still never arrives; half the limit in lane arrives
)
def test_cli_evaluates_a_constant_action_on_the_same_seeds(action, outcome):
    from learningflow.cli.main import app

    args = ["eval", "--constant-action", action, "-n", "2", "-s", "overtaking", "-d", "empty"]
    result = CliRunner().invoke(app, [*args, "--controller", "highway", "--processes", "1", "--json"])
    assert result.exit_code == 0, result.output
    payload = json.loads(result.output.strip().splitlines()[-1])
    assert payload["algorithm"] == f"constant {action}" and f"CONSTANT {action} policy" in result.output
    (cell,) = payload["cells"]
    assert cell[outcome] == cell["episodes"] == 2


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["--constant-action", "3,2"], "three integers like 3,2,0 (waypoint 0-4, speed 0-4 (0, 25, 50, 75, 100 %"),
        (["--constant-action", "3,5,0"], "out of range"),
        (["--constant-action", "3,2,0", "--run-id", "1"], "not both"),
        (["--constant-action", "best"], "best needs exactly one --scenario"),
        (["--constant-action", "best", "-s", "merging", "-s", "overtaking"], "best needs exactly one --scenario"),
        (["--constant-action", "best", "-s", "highway"], "unknown 'highway'; valid: merging"),
        (["--constant-action", "bset"], "or 'best'"),
    ],
)
def test_cli_refuses_a_bad_constant_action_before_any_work(args, words):
    from learningflow.cli.main import app

    result = CliRunner().invoke(app, ["eval", *args, "-n", "1"])
    assert result.exit_code == 2 and words in " ".join(result.output.replace("│", " ").split())


def test_constant_actions_are_ranked_on_the_validation_seeds_best_first():
    from learningflow.rl.open_loop import rank_constants
    from learningflow.rl.reference_policy import ConstantPolicy

    every = ConstantPolicy.every()
    assert len(every) == 75 == len(set(every)) and every[0].action == (0, 0, 0) and every[-1].action == (4, 4, 2)
    still, slow, half = ConstantPolicy((3, 0, 1)), ConstantPolicy((0, 1, 1)), ConstantPolicy((3, 2, 1))
    seen = []
    ranking = rank_constants(
        "overtaking",
        ["empty"],
        2,
        processes=2,
        env_config=FAST_ENV,
        actions=[still, slow, half],
        progress=lambda done, jobs: seen.append((done, jobs)),
    )
    # half the limit arrives on the empty road; a quarter of it and standing still run out of time: a tie, which
    # keeps the given order
    assert ranking == [(half, 100.0), (still, 0.0), (slow, 0.0)]
    assert seen[-1] == (3, 3) and [d for d, _ in seen] == [1, 2, 3]


@pytest.mark.slow
def test_cli_evaluates_the_best_constant_action_of_the_validation_seeds():
    from learningflow.cli.main import app

    args = ["eval", "--constant-action", "best", "-n", "2", "-s", "overtaking", "-d", "empty"]
    result = CliRunner().invoke(app, [*args, "--controller", "highway", "--json"])
    assert result.exit_code == 0, result.output
    payload = json.loads(result.output.strip().splitlines()[-1])
    assert "Best constant actions of 75 on overtaking" in " ".join(result.output.split())
    assert payload["algorithm"] == "constant 0,2,0"  # the first of the 100 % actions in index order
    assert "evaluating the best, constant 0,2,0, on the evaluation seeds" in result.output
