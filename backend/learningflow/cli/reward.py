"""`learningflow reward check FILE --scenario NAME`: the pipeline's reward checks, for a file."""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.table import Table

from learningflow.cli import consoles
from learningflow.reward import (
    RewardCheckReport,
    RewardCodeError,
    SandboxEnvironmentError,
    check_reward,
    compile_reward,
)
from learningflow.reward.states import DEFAULT_N_STATES, DEFAULT_SEED, recorded_states
from learningflow.sim.scenarios import SCENARIOS

app = typer.Typer(help="Reward programs: check a hand-written or generated reward before training.")

EXIT_REJECTED = 1
EXIT_ENVIRONMENT = 2  # the sandbox or the simulator failed: not the reward code's fault


@app.callback()
def _group() -> None:
    """Reward programs: check a hand-written or generated reward before training."""


@app.command()
def check(
    file: Annotated[
        Path,
        typer.Argument(exists=True, dir_okay=False, readable=True, help="Python file with `def reward(state):`."),
    ],
    scenario: Annotated[str, typer.Option("--scenario", help="Scenario whose states to record.")],
    n_states: Annotated[int, typer.Option(help="States to record for the dry run.")] = (DEFAULT_N_STATES),
    seed: Annotated[int, typer.Option(help="Seed of the recording drive.")] = DEFAULT_SEED,
    json_output: Annotated[bool, typer.Option("--json", help="Print the report as one JSON line.")] = False,
) -> None:
    """Validate, dry-run and size up FILE exactly as the pipeline does; exit 1 if rejected."""
    console = consoles.console(highlight=False)
    try:
        code = file.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise typer.BadParameter(
            f"{file} is not UTF-8 text (a binary file?); give a Python source file", param_hint="FILE"
        ) from None
    if scenario not in SCENARIOS:
        raise typer.BadParameter(
            f"unknown scenario {scenario!r}; valid scenarios: {', '.join(SCENARIOS)}", param_hint="--scenario"
        )
    start = time.perf_counter()
    try:
        compile_reward(code)  # the static checks first: code they refuse needs no recorded states
        states = recorded_states(scenario, n_states, seed)
    except RewardCodeError:
        states = None  # check_reward rejects it the same way, before it needs any state
    try:
        report = check_reward(code, scenario, states)
    except SandboxEnvironmentError as exc:
        console.print(f"[bold yellow]sandbox error[/] (not a verdict on the reward code): {exc}")
        raise typer.Exit(EXIT_ENVIRONMENT) from None
    seconds = time.perf_counter() - start
    if json_output:
        typer.echo(json.dumps({**report.to_dict(), "seconds": round(seconds, 3)}))
    else:
        _print_report(console, file, report)
        console.print(f"checked in {seconds:.2f} s")
    if not report.ok:
        raise typer.Exit(EXIT_REJECTED)


def _print_report(console: Console, file: Path, report: RewardCheckReport) -> None:
    verdict = "[bold green]ACCEPTED[/]" if report.ok else "[bold red]REJECTED[/]"
    console.print(f"{verdict}  {file}  (scenario {report.scenario}, sha256 {report.code_hash[:12]})")
    if report.n_states:
        timing = f", {report.call_us:.1f} us per call" if report.call_us is not None else ""
        console.print(f"dry run over {report.n_states} recorded states + {report.n_probes} probes{timing}")
    for error in report.errors:
        console.print(f"[red]error:[/] {error}", soft_wrap=True)
    for warning in report.warnings:
        console.print(f"[yellow]warning:[/] {warning}", soft_wrap=True)
    if report.component_ranges:
        table = Table(title="component ranges over the dry run")
        for column in ("component", "min", "mean", "max"):
            table.add_column(column, justify="left" if column == "component" else "right")
        for name, (lo, mean, hi) in report.component_ranges.items():
            table.add_row(name, f"{lo:.4g}", f"{mean:.4g}", f"{hi:.4g}")
        console.print(table)


if __name__ == "__main__":
    app()
