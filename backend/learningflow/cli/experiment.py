"""`learningflow experiment`: start a grid of runs on this deployment's database and broker (or on worker
processes of its own with `--local N`), follow it with a progress bar, show its table, export its report."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path
from typing import Annotated

import typer

from learningflow.cli import consoles
from learningflow.cli.experiment_view import (
    AlgorithmsOpt,
    BudgetsOpt,
    EpisodesOpt,
    EvalEpisodesOpt,
    EvalSeedOpt,
    MethodsOpt,
    NameOpt,
    NEnvsOpt,
    PresetOpt,
    ReviewOpt,
    RewardOpt,
    ScenariosOpt,
    SeedsOpt,
    SelectLastOpt,
    StageOpt,
    ValidationEpisodesOpt,
    follow_experiment,
    print_experiment,
    spec_from_options,
)
from learningflow.cli.remote import Format

app = typer.Typer(
    help="Experiments: the paper's tables over seeds (scenarios x methods x learners x seeds).", no_args_is_help=True
)
console = consoles.console()


def local_n_envs(count: int) -> int:
    """Environment processes per run when `count` local workers share this machine's cores."""
    from learningflow.rl.envs import default_n_envs

    return max(1, default_n_envs() // count)


def workers(count: int) -> list[subprocess.Popen]:
    """`count` Celery worker processes on this machine's broker; they share its cores. A run trains with the
    environment processes it was created with; the workers' own default (the cores divided among them) applies only
    to runs stored before runs kept theirs."""
    from learningflow.cli.embedded import worker_command

    env = {**os.environ, "LEARNINGFLOW_N_ENVS": str(local_n_envs(count))}
    logs = Path(os.environ.get("LEARNINGFLOW_DATA_DIR", ".var")) / "logs"
    logs.mkdir(parents=True, exist_ok=True)
    return [
        subprocess.Popen(
            worker_command(1), env=env, stdout=open(logs / f"experiment-worker{i}.log", "a"), stderr=subprocess.STDOUT
        )
        for i in range(count)
    ]


def _data(experiment_id: int) -> dict:
    from learningflow.reports.experiment import experiment_data
    from learningflow.store.db import session_scope

    with session_scope() as session:
        return experiment_data(session, experiment_id)


def follow(experiment_id: int) -> dict:
    """A progress bar until the experiment is done, stopped, paused or waits for a person."""
    return follow_experiment(lambda: _data(experiment_id))


@app.command()
def start(
    preset: PresetOpt = None,
    seeds: SeedsOpt = "3",
    episodes: EpisodesOpt = None,
    stage_episodes: StageOpt = None,
    reward_interval: RewardOpt = None,
    scenarios: ScenariosOpt = None,
    methods: MethodsOpt = None,
    algorithms: AlgorithmsOpt = None,
    eval_episodes: EvalEpisodesOpt = None,
    eval_seed: EvalSeedOpt = None,
    review: ReviewOpt = None,
    name: NameOpt = None,
    budgets: BudgetsOpt = None,
    select_last: SelectLastOpt = None,
    validation_episodes: ValidationEpisodesOpt = None,
    n_envs: NEnvsOpt = None,
    local: Annotated[
        int,
        typer.Option(
            min=0, help="Run N worker processes here (no deployment needed); 0: the deployment's workers take the runs."
        ),
    ] = 0,
    detach: Annotated[bool, typer.Option(help="Print the id and return; the workers go on.")] = False,
) -> None:
    """Create an experiment (one ordinary, auto-approved run per grid point), queue its runs, follow them."""
    body = spec_from_options(locals())
    if local and n_envs is None:  # the local workers share this machine's cores
        body["n_envs"] = local_n_envs(local)
    from pydantic import ValidationError

    from learningflow.cli.embedded import migrate
    from learningflow.cli.local_processes import stop_processes
    from learningflow.experiments.lifecycle import create_experiment
    from learningflow.queue import CeleryDispatcher
    from learningflow.schemas import ExperimentCreate

    try:
        spec = ExperimentCreate.model_validate(body)
    except ValidationError as exc:
        msgs = "; ".join(f"{'.'.join(map(str, e['loc'])) or 'experiment'}: {e['msg']}" for e in exc.errors())
        typer.echo(f"error: {msgs.replace('Value error, ', '')}", err=True)
        raise typer.Exit(2) from None
    migrate()
    procs = workers(local) if local else []
    try:
        experiment = create_experiment(spec, "cli", CeleryDispatcher())
        typer.echo(experiment.id)
        console.print(
            f"experiment {experiment.id}: {spec.run_count} runs queued"
            + (
                f" on {local} local worker processes"
                if local
                else " (the deployment's workers take them; none running? add --local N)"
            ),
            highlight=False,
        )
        if detach:
            return
        data = follow(experiment.id)
        print_experiment(console, data)
    except KeyboardInterrupt:
        console.print(
            "interrupted: the runs stay stored and go on when workers run again "
            "(`learningflow worker`, or `learningflow experiment resume ID --local N`)"
        )
        raise typer.Exit(130) from None
    finally:
        stop_processes(procs)


@app.command()
def resume(
    experiment: Annotated[int, typer.Argument(help="Experiment id.")],
    local: Annotated[int, typer.Option(min=0, help="Run N worker processes here until it is done.")] = 0,
) -> None:
    """Follow an experiment again (its runs resume on whichever workers run; `--local N` brings some)."""
    from learningflow.cli.local_processes import stop_processes

    procs = workers(local) if local else []
    try:
        print_experiment(console, follow(experiment))
    finally:
        stop_processes(procs)


@app.command()
def show(experiment: Annotated[int, typer.Argument(help="Experiment id.")]) -> None:
    """Print an experiment's state, its Table I and the differences against vanilla."""
    from learningflow.runs import NotFound

    try:
        print_experiment(console, _data(experiment))
    except NotFound as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(1) from None


@app.command()
def report(
    experiment: Annotated[int, typer.Argument(help="Experiment id.")],
    format: Annotated[Format, typer.Option("--format", help="html, md, json or pdf.")] = Format.md,
    output: Annotated[Path | None, typer.Option(help="File (default: learningflow-experiment-ID.FORMAT).")] = None,
) -> None:
    """Write an experiment's report (the HTML one opens offline)."""
    import json

    from learningflow.reports import experiment as exports
    from learningflow.reports.export import to_pdf

    data = _data(experiment)
    target = output or Path(f"learningflow-experiment-{experiment}.{format.value}")
    rendered = {
        Format.json: lambda: json.dumps(data, indent=2),
        Format.md: lambda: exports.to_markdown(data),
        Format.html: lambda: exports.to_html(data),
        Format.pdf: lambda: to_pdf(exports.to_html(data)),
    }[format]()
    target.write_bytes(rendered if isinstance(rendered, bytes) else rendered.encode("utf-8"))
    console.print(f"wrote {target}", highlight=False)
