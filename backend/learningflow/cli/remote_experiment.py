"""`learningflow remote experiment`: experiments on a running server over HTTP (start with a progress bar, show,
download the report); the connection and errors are `learningflow remote`'s."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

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
from learningflow.cli.remote import Format, _call, _download, err, out

app = typer.Typer(
    help="Experiments on the server: start a grid of runs, follow it, show its table, download its report.",
    no_args_is_help=True,
)


@app.command("start")
def experiment_start(
    ctx: typer.Context,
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
    follow: Annotated[bool, typer.Option(help="Show a progress bar until it is done (Ctrl-C detaches).")] = True,
) -> None:
    """Start an experiment (POST /api/experiments) and print its id; the server's workers train its runs."""
    body = spec_from_options(locals())
    e = _call(ctx, "POST", "/api/experiments", "start experiments", json=body)
    typer.echo(e["id"])
    err.print(f"started experiment {e['id']} {e['name']!r}: {e['runs']} runs", markup=False, highlight=False)
    if follow:
        try:
            print_experiment(
                out, follow_experiment(lambda: _call(ctx, "GET", f"/api/experiments/{e['id']}", "read experiments"))
            )
        except KeyboardInterrupt:
            err.print("detached: the experiment goes on on the server", markup=False, highlight=False)


@app.command("show")
def experiment_show(ctx: typer.Context, experiment: Annotated[int, typer.Argument(help="Experiment id.")]) -> None:
    """Print an experiment's state, its Table I and the differences against vanilla."""
    print_experiment(out, _call(ctx, "GET", f"/api/experiments/{experiment}", "read experiments"))


@app.command("report")
def experiment_report(
    ctx: typer.Context,
    experiment: Annotated[int, typer.Argument(help="Experiment id.")],
    format: Annotated[Format, typer.Option("--format", help="html, md, json or pdf.")] = Format.md,
    output: Annotated[Path | None, typer.Option(help="File (default: learningflow-experiment-ID.FORMAT).")] = None,
) -> None:
    """Download an experiment's report and write it to a file."""
    default = Path(f"learningflow-experiment-{experiment}.{format.value}")
    _download(ctx, f"/experiments/{experiment}/report.{format.value}", output or default)
