"""How experiments read on the command line: options into an ExperimentCreate body, a progress bar, and an
experiment (the API's ExperimentDetail) as terminal tables; shared by `learningflow experiment` (local) and
`learningflow remote experiment` (over HTTP)."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Annotated

import typer
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, TextColumn, TimeElapsedColumn, TimeRemainingColumn
from rich.table import Table
from rich.text import Text

from learningflow.cli import consoles

# The grid options of `experiment start` (local and remote): left out, the preset's or the server's defaults apply.
PresetOpt = Annotated[
    str | None,
    typer.Option(help="table1: the five methods with PPO; table2: DQN and SAC with and without LearningFlow."),
]
SeedsOpt = Annotated[
    str,
    typer.Option(help="Training seeds: a count N (seeds 0 .. N-1) or a comma list (7,8,9; '7,' is the one seed 7)."),
]
EpisodesOpt = Annotated[int | None, typer.Option("--episodes", "-n", help="Training episodes per run (default 1000).")]
StageOpt = Annotated[int | None, typer.Option(help="Episodes per stage (N_C, default 100).")]
RewardOpt = Annotated[int | None, typer.Option(help="Episodes between reward revisions (N_R, default 1000).")]
ScenariosOpt = Annotated[str | None, typer.Option(help="Comma list (default: the preset's, or both).")]
MethodsOpt = Annotated[str | None, typer.Option(help="Comma list (default: the preset's, or vanilla,learningflow).")]
AlgorithmsOpt = Annotated[str | None, typer.Option(help="Comma list (default: the preset's, or ppo).")]
EvalEpisodesOpt = Annotated[int | None, typer.Option(help="Evaluation episodes per cell (default 100, as the paper).")]
EvalSeedOpt = Annotated[int | None, typer.Option(help="First evaluation seed (default: far above any training seed).")]
ReviewOpt = Annotated[str | None, typer.Option(help="auto (default), or manual: a person reviews the agents' runs.")]
NameOpt = Annotated[str | None, typer.Option(help="Experiment name shown in the dashboard.")]
BudgetsOpt = Annotated[
    str | None,
    typer.Option(
        help="Episode budgets whose policies are evaluated, comma list (default: 500,1000,2000 below the "
        "total, and the total)."
    ),
]
SelectLastOpt = Annotated[
    int | None,
    typer.Option(
        help="Each budget's policy: the best of the last K checkpoints on validation seeds (default 3; "
        "1: the latest checkpoint)."
    ),
]
ValidationEpisodesOpt = Annotated[
    int | None,
    typer.Option(
        help="Validation episodes per density each checkpoint of --select-last is scored on (default 10; more "
        "makes the choice less noisy and the evaluation longer)."
    ),
]

NEnvsOpt = Annotated[
    int | None,
    typer.Option(
        help="Environment processes every run trains with, fixed for its stages (PPO's rollout is n_steps x n_envs, "
        "so runs reproduce only with the same number; default: the cores divided among --local workers, else the "
        "cores of the machine that creates the runs)."
    ),
]

SETTLED = ("done", "stopped")  # the progress bar stops following here, or at a WAITING state seen twice in a row
WAITING = ("paused", "awaiting review")
# s of progress the ETA's speed is averaged over: episodes arrive a stage (100) at a time, so rich's default 30 s
# window made the ETA jump between stages
ETA_WINDOW_S = 300.0


def parse_seeds(text: str) -> list[int]:
    """'3' -> [0, 1, 2]; '7,8,9' -> [7, 8, 9]; '7,' -> [7]."""
    words = [w.strip() for w in text.split(",")]
    if len(words) == 1 and words[0].isdigit():
        return list(range(int(words[0])))
    seeds = [w for w in words if w]
    bad = [w for w in seeds if not w.isdigit()]
    if bad or not seeds:
        raise typer.BadParameter(
            f"not a seed count or list: {text!r}; give a count N or seeds like 7,8,9", param_hint="--seeds"
        )
    return [int(w) for w in seeds]


def _names(text: str | None) -> list[str] | None:
    return [w.strip() for w in text.split(",") if w.strip()] if text else None


GRID_OPTIONS = ("preset", "seeds", "episodes", "stage_episodes", "reward_interval", "scenarios", "methods")
GRID_OPTIONS += ("algorithms", "eval_episodes", "eval_seed", "review", "name", "budgets", "n_envs")
GRID_OPTIONS += ("select_last", "validation_episodes")


def spec_from_options(options: dict) -> dict:
    """The ExperimentCreate body from a command's options (its `locals()`): the grid options given, lists from
    comma text, seeds from a count or a list, `episodes` as total_episodes; the rest takes the defaults."""
    given = {k: options[k] for k in GRID_OPTIONS if options.get(k) is not None}
    body = {("total_episodes" if k == "episodes" else k): v for k, v in given.items()}
    for key in ("scenarios", "methods", "algorithms"):
        if key in body:
            body[key] = _names(body[key])
    if "seeds" in body:
        body["seeds"] = parse_seeds(body["seeds"])
    if "budgets" in body:
        body["budgets"] = parse_budgets(body["budgets"])
    selection = {k: body.pop(o) for k, o in (("last", "select_last"), ("episodes", "validation_episodes")) if o in body}
    if selection:
        body["selection"] = selection
    return body


def parse_budgets(text: str) -> list[int]:
    """'500,1000' -> [500, 1000]."""
    words = [w.strip() for w in text.split(",") if w.strip()]
    if not words or not all(w.isdigit() for w in words):
        raise typer.BadParameter(
            f"not a list of episode counts: {text!r}; give e.g. 500,1000,2000", param_hint="--budgets"
        )
    return [int(w) for w in words]


def follow_experiment(read: Callable[[], dict], poll_s: float = 2.0, console: Console | None = None) -> dict:
    """A progress bar over every run's episodes (and its evaluation) from `read()` (an ExperimentDetail), until
    the experiment is done or stopped, or halts for a person (paused, awaiting review); returns the last read."""
    console = console or consoles.console(stderr=True)
    data = read()
    total = len(data["runs"]) * (data["experiment"]["spec"]["total_episodes"] + 1)  # + 1: its evaluation
    columns = (
        TextColumn("[bold]experiment {task.fields[id]}[/] {task.fields[status]}"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("{task.fields[runs]}"),
        TimeElapsedColumn(),
        TextColumn("ETA"),
        TimeRemainingColumn(),
    )
    with consoles.LoggedProgress(*columns, console=console, speed_estimate_period=ETA_WINDOW_S) as progress:
        task = progress.add_task("", total=total, id=data["experiment"]["id"], status="", runs="")
        halted = False
        while True:
            e = data["experiment"]
            done = sum(r["episodes_done"] + r["evaluated"] for r in data["runs"])
            runs_text = (
                f"episodes and evaluations; runs {e['finished']}/{e['runs']} finished, {e['evaluated']} evaluated"
            )
            progress.update(task, completed=done, status=e["status"], runs=runs_text)
            if e["status"] in SETTLED or (e["status"] in WAITING and halted):
                return data
            halted = e["status"] in WAITING  # a person's turn only if it lasts: an auto run passes through it
            time.sleep(poll_s)
            data = read()


def _ci(c: dict, signed: bool = False) -> str:
    if c["mean"] is None:
        return "-"
    f = "{:+.1f}" if signed else "{:.1f}"
    text = f.format(c["mean"])
    return text + (f" [{f.format(c['low'])}, {f.format(c['high'])}]" if c["low"] is not None else "")


def _sct(cell: dict) -> str:
    """Success with its interval, collision and timeout as means: one density of Table I in a terminal."""
    means = [cell[o]["mean"] for o in ("collision", "timeout")]
    return f"{_ci(cell['success'])} " + " ".join("-" if m is None else f"{m:.0f}" for m in means)


def print_experiment(console: Console, data: dict) -> None:
    """State, the numeric stacks it was trained with, Table I (success % per density), the success differences
    against the baseline with verdicts, success at every budget with its paired difference, and the runs left out."""
    from learningflow.experiments.results import trained_with  # the domain, imported only when a table is shown

    e, t = data["experiment"], data["table"]
    console.print(
        Text(
            f"experiment {e['id']} {e['name']!r}: {e['status']}, {e['finished']}/{e['runs']} runs finished, "
            f"{e['evaluated']} evaluated"
        )
    )
    console.print(Text("trained with " + trained_with(data.get("environments", []))))
    if not t["rows"]:
        console.print(Text(f"no run evaluated yet ({t['waiting']} on their way)"))
    else:
        table = Table("scenario", "method", "learner", "seeds", *[f"{d}: S [95% CI] C TO %" for d in t["densities"]])
        table.title = "Table I: " + t["mean_ci"]
        for row in t["rows"]:
            cells = [_sct(row["cells"][d]) for d in t["densities"]]
            table.add_row(*map(Text, [row["scenario"], row["label"], row["algorithm"].upper(), str(row["n"]), *cells]))
        console.print(table)
    if t["differences"]:
        table = Table("scenario", "method", "learner", "pairs", *[f"{d} ΔS" for d in t["densities"]])
        table.title = "success against " + t["baseline"] + ": " + t["diff_ci"]
        for row in t["differences"]:
            cells = [
                f"{_ci(row['cells'][d]['success'], True)} {row['cells'][d]['success']['verdict']}"
                for d in t["densities"]
            ]
            table.add_row(*map(Text, [row["scenario"], row["label"], row["algorithm"].upper(), str(row["n"]), *cells]))
        console.print(table)
    budgets = [b for b in data.get("budgets", []) if b["table"]["rows"]]
    if budgets:
        table = Table("budget", "scenario", "method", "seeds", *[f"{d}: S [95% CI] / ΔS" for d in t["densities"]])
        table.title = "success % of each budget's policy, and the paired difference against " + t["baseline"]
        for b in budgets:
            for row in b["table"]["rows"]:
                paired = row.get("paired")
                cells = [
                    _ci(row["cells"][d]["success"], False) + (f" / {_ci(paired[d]['success'], True)}" if paired else "")
                    for d in t["densities"]
                ]
                table.add_row(*map(Text, [str(b["budget"]), row["scenario"], row["label"], str(row["n"]), *cells]))
        console.print(table)
    for r in t["excluded"]:
        console.print(
            Text(f"left out: run {r['run_id']} ({r['scenario']} {r['method']} seed {r['seed']}): {r['reason']}")
        )
