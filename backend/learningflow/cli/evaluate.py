"""`learningflow eval CHECKPOINT`: the S/C/TO matrix of a policy, printed as in the paper's Table I."""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer
from rich.progress import BarColumn, MofNCompleteColumn, TextColumn, TimeElapsedColumn
from rich.table import Table

from learningflow.cli.consoles import LoggedProgress, console
from learningflow.sim.curriculum import DENSITIES
from learningflow.sim.outcomes import OUTCOMES
from learningflow.sim.scenarios import PAPER_SCENARIOS, SCENARIOS

if TYPE_CHECKING:  # torch and SB3 load only when a matrix is run: every other command starts fast
    from learningflow.rl.evaluation import EvalMatrix

_SCENARIO_HELP = (
    f"Scenario(s) to test, of {', '.join(SCENARIOS)}; repeat the option. Default: {', '.join(PAPER_SCENARIOS)}."
)
_DENSITY_HELP = f"Densities to test; repeat the option. Default: all ({', '.join(DENSITIES)})."
_CONTROLLER_HELP = "Low-level controller: mpc (the paper's) or highway (highway-env's, fast; for smoke checks)."
_DENSITY_TITLES = {"empty": "Empty", "low": "Low Density", "medium": "Medium Density", "high": "High Density"}


def matrix_table(matrix: EvalMatrix, title: str = "") -> Table:
    """Rows = scenarios, columns = S/C/TO (%) per density, as in the paper."""
    densities = [d for d in DENSITIES if any(c.density == d for c in matrix.cells)]
    table = Table(title=title or f"{matrix.algorithm.upper()} policy, {matrix.episodes_per_cell} episodes per cell")
    table.add_column("Scenario")
    for d in densities:
        for outcome in ("S", "C", "TO"):
            table.add_column(
                f"{_DENSITY_TITLES[d]}\n{outcome}(%)" if outcome == "S" else f"\n{outcome}(%)", justify="right"
            )
    for scenario in dict.fromkeys(c.scenario for c in matrix.cells):
        row = [scenario.capitalize()]
        for d in densities:
            cell = matrix.cell(scenario, d)
            row += [f"{cell.percent(o):.0f}" for o in OUTCOMES]
        table.add_row(*row)
    return table


def _check_run(run_id: int) -> Path | None:
    """The run must exist; returns its final policy (its selection rule over its checkpoints), if any."""
    from learningflow import evaluations
    from learningflow.runs import NotFound

    try:
        final = evaluations.final_checkpoint(run_id)
    except NotFound:
        raise typer.BadParameter(f"run {run_id} does not exist", param_hint="--run-id") from None
    if final is None:
        return None
    path, record = final
    if record:
        console().print(f"run {run_id}'s final policy: {path} (by {record['rule']})", highlight=False)
    return Path(path)


def _run_scenario(run_id: int) -> str:
    from learningflow.store.db import session_scope
    from learningflow.store.models import Run

    with session_scope() as session:
        return session.get(Run, run_id).scenario


def _constant(text: str, checkpoint: Path | None, run_id: int | None) -> str | None:
    """The job name of a constant action (`ConstantPolicy.job_name`), or None for 'best', checked before any work."""
    from learningflow.rl.reference_policy import ConstantPolicy

    if checkpoint is not None or run_id is not None:
        raise typer.BadParameter(
            "evaluate a constant action or a checkpoint / run, not both", param_hint="--constant-action"
        )
    if text == "best":
        return None
    try:
        return ConstantPolicy.parse(text).job_name
    except ValueError as exc:
        raise typer.BadParameter(f"{exc}; or 'best'", param_hint="--constant-action") from None


def _best_constant(scenarios: list[str] | None, densities: list[str], processes: int, env_config: dict | None) -> str:
    """Rank every constant action on the validation seeds (`rl.open_loop`), show the best five, return the best's
    job name."""
    from learningflow.rl.open_loop import rank_constants
    from learningflow.rl.reference_policy import ConstantPolicy
    from learningflow.rl.selection import Selection

    if not scenarios or len(scenarios) != 1:
        raise typer.BadParameter(
            "--constant-action best needs exactly one --scenario (each scenario has its own best action)",
            param_hint="--constant-action",
        )
    validation, out = Selection(), console()
    total = len(ConstantPolicy.every())
    columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn())
    with LoggedProgress(*columns, console=out, transient=True) as bar:
        task = bar.add_task(f"{total} constant actions on validation seeds")
        ranking = rank_constants(
            scenarios[0],
            densities,
            episodes=validation.episodes,
            seed_base=validation.seed,
            processes=processes or None,
            env_config=env_config,
            progress=lambda done, jobs: bar.update(task, completed=done, total=jobs),
        )
    table = Table(
        title=f"Best constant actions of {total} on {scenarios[0]}: success % over {', '.join(densities)}, "
        f"{validation.episodes} validation episodes each (first seed {validation.seed})"
    )
    table.add_column("action (waypoint, speed, lane change)")
    table.add_column("validation S(%)", justify="right")
    for policy, success in ranking[:5]:
        table.add_row(policy.text, f"{success:.1f}")
    out.print(table)
    best = ranking[0][0]
    out.print(f"evaluating the best, {best.label}, on the evaluation seeds", highlight=False)
    return best.job_name


def store_evaluation(run_id: int, matrix: EvalMatrix) -> int:
    """Keep the matrix with its run (table `evaluation`); returns its id."""
    from learningflow.store.db import session_scope
    from learningflow.store.models import Evaluation, Run

    with session_scope() as session:
        if session.get(Run, run_id) is None:
            raise typer.BadParameter(f"run {run_id} does not exist", param_hint="--run-id")
        row = Evaluation(
            run_id=run_id,
            checkpoint=matrix.checkpoint,
            algorithm=matrix.algorithm,
            episodes_per_cell=matrix.episodes_per_cell,
            cells=matrix.to_dict()["cells"],
            seconds=matrix.seconds,
        )
        session.add(row)
        session.flush()
        return int(row.id)


def evaluate(
    checkpoint: Annotated[
        Path | None,
        typer.Argument(
            help="Checkpoint file written by a stage (DATA_DIR/checkpoints/runN/stageK.zip); "
            "omit it with --run-id to take that run's final policy (its latest checkpoint, or the best of its last "
            "ones on validation seeds when the run was trained with --select-last)."
        ),
    ] = None,
    episodes: Annotated[
        int, typer.Option("--episodes", "-n", min=1, help="Episodes per cell (the paper uses 100).")
    ] = 100,
    scenario: Annotated[list[str] | None, typer.Option("--scenario", "-s", help=_SCENARIO_HELP)] = None,
    density: Annotated[list[str] | None, typer.Option("--density", "-d", help=_DENSITY_HELP)] = None,
    processes: Annotated[int, typer.Option(min=0, help="Cells evaluated in parallel processes (0: one per cell).")] = 0,
    run_id: Annotated[int | None, typer.Option(help="Store the matrix with this run (table `evaluation`).")] = None,
    controller: Annotated[str, typer.Option(help=_CONTROLLER_HELP)] = "mpc",
    constant_action: Annotated[
        str | None,
        typer.Option(
            help="Evaluate a constant action instead of a checkpoint, three indices W,S,L (waypoint, speed fraction, "
            "lane change; e.g. 3,2,0: the fourth waypoint at half the limit, lane change left): the open-loop floor "
            "a learned policy must beat on the same seeds. 'best': the best of all 75 on the validation seeds "
            "(10 episodes per density, one --scenario, one process per core by default), then evaluated like any "
            "policy."
        ),
    ] = None,
    json_output: Annotated[bool, typer.Option("--json", help="Print the matrix as JSON on the last line.")] = False,
) -> None:
    """Run the S/C/TO matrix: each scenario x density, motion mode random, deterministic policy, fixed seeds."""
    if controller not in ("mpc", "highway"):
        raise typer.BadParameter("use mpc or highway", param_hint="--controller")
    for given, valid, flag in ((scenario, SCENARIOS, "--scenario"), (density, DENSITIES, "--density")):
        unknown = [v for v in given or [] if v not in valid]
        if unknown:
            raise typer.BadParameter(
                f"unknown {', '.join(map(repr, unknown))}; valid: {', '.join(valid)}", param_hint=flag
            )
    env_config = {"low_level": controller} if controller != "mpc" else None
    if constant_action is not None:
        checkpoint = _constant(constant_action, checkpoint, run_id) or _best_constant(
            scenario, list(density or DENSITIES), processes, env_config
        )
    if run_id is not None:
        latest = _check_run(run_id)  # before the work, not after
        checkpoint = checkpoint or latest
        scenario = scenario or list(dict.fromkeys([*PAPER_SCENARIOS, _run_scenario(run_id)]))
    if checkpoint is None and run_id is not None:
        raise typer.BadParameter(
            f"run {run_id} has no checkpoint yet (no stage has finished training); wait for its first stage, "
            "or give a CHECKPOINT file",
            param_hint="--run-id",
        )
    if checkpoint is None:
        raise typer.BadParameter("give a CHECKPOINT file, or --run-id to use the run's latest one")
    from learningflow.rl.checkpoint import CheckpointError
    from learningflow.rl.evaluation import evaluate_matrix

    try:
        matrix = evaluate_matrix(
            checkpoint,
            scenarios=list(scenario or PAPER_SCENARIOS),
            densities=list(density or DENSITIES),
            episodes=episodes,
            processes=processes or None,
            env_config=env_config,
        )
    except CheckpointError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None
    except ValueError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None
    out = console()
    out.print(matrix_table(matrix))
    out.print(
        f"{sum(c.episodes for c in matrix.cells)} episodes in {matrix.seconds:.1f} s "
        f"({matrix.episodes_per_second:.2f} episodes/s)"
    )
    if run_id is not None:
        out.print(f"stored as evaluation {store_evaluation(run_id, matrix)} of run {run_id}")
    if json_output:
        print(json.dumps(matrix.to_dict()))
