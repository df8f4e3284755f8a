"""How experiments read on the command line: the `--seeds` option, and an experiment (the API's
ExperimentDetail) as terminal tables; shared by `learningflow experiment` and `learningflow remote experiment`."""

from __future__ import annotations

import typer
from rich.console import Console
from rich.table import Table
from rich.text import Text

SEEDS_HELP = "Training seeds: a count N (seeds 0 .. N-1) or a comma list (e.g. 7,8,9; a single seed 7 is '7,')."


def parse_seeds(text: str) -> list[int]:
    """'3' -> [0, 1, 2]; '7,8,9' -> [7, 8, 9]; '7,' -> [7]."""
    words = [w.strip() for w in text.split(",")]
    if len(words) == 1 and words[0].isdigit():
        return list(range(int(words[0])))
    seeds = [w for w in words if w]
    bad = [w for w in seeds if not w.isdigit()]
    if bad or not seeds:
        raise typer.BadParameter(f"not a seed count or list: {text!r}; {SEEDS_HELP}", param_hint="--seeds")
    return [int(w) for w in seeds]


def _ci(c: dict, signed: bool = False) -> str:
    if c["mean"] is None:
        return "-"
    f = "{:+.1f}" if signed else "{:.1f}"
    text = f.format(c["mean"])
    return text + (f" [{f.format(c['low'])}, {f.format(c['high'])}]" if c["low"] is not None else "")


def print_experiment(console: Console, data: dict) -> None:
    """State, Table I (success % per density), the success differences against the baseline with verdicts,
    and the runs left out."""
    e, t = data["experiment"], data["table"]
    console.print(
        Text(
            f"experiment {e['id']} {e['name']!r}: {e['status']}, {e['finished']}/{e['runs']} runs finished, "
            f"{e['evaluated']} evaluated"
        )
    )
    if not t["rows"]:
        console.print(Text(f"no run evaluated yet ({t['waiting']} on their way)"))
    else:
        table = Table("scenario", "method", "learner", "seeds", *[f"{d} S/C/TO %" for d in t["densities"]])
        table.title = "Table I: " + t["mean_ci"]
        for row in t["rows"]:
            cells = [" / ".join(_ci(row["cells"][d][o]) for o in t["outcomes"]) for d in t["densities"]]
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
    for r in t["excluded"]:
        console.print(
            Text(f"left out: run {r['run_id']} ({r['scenario']} {r['method']} seed {r['seed']}): {r['reason']}")
        )
