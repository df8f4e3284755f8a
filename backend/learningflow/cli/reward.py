"""`learningflow reward check FILE --scenario NAME`: the pipeline's reward checks, for a file."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.table import Table

from learningflow.cli import consoles
from learningflow.reward import RewardCheckReport, SandboxEnvironmentError, check_reward
from learningflow.reward.states import DEFAULT_N_STATES, DEFAULT_SEED, recorded_states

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
        states = recorded_states(scenario, n_states, seed)
        report = check_reward(file.read_text(), scenario, states)
    except ValueError as exc:  # unknown scenario
        raise typer.BadParameter(str(exc), param_hint="--scenario") from None
    except SandboxEnvironmentError as exc:
        console.print(f"[bold yellow]sandbox error[/] (not a verdict on the reward code): {exc}")
        raise typer.Exit(EXIT_ENVIRONMENT) from None
    if json_output:
        typer.echo(report.to_json())
    else:
        _print_report(console, file, report)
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
