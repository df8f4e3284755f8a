"""`learningflow bench NAME`: benchmarks that print numbers (with --json, a last line of flat JSON)."""

from __future__ import annotations

import importlib

import typer

app = typer.Typer(help="Benchmarks: print a table; with --json the last line is one flat JSON object.")

# name -> (module with `run(json_output: bool) -> dict`, what it measures)
BENCHMARKS = {
    "page": (
        "learningflow.cli.bench_page",
        "Run page of a 200,000-episode run: render time, cold loads in Chromium, bytes (run_page_ms_200k, ...).",
    ),
    "sim": (
        "learningflow.cli.bench_sim",
        "Scenario steps/s with and without the MPC, vs stock highway-env, MPC solves.",
    ),
    "sim-profile": (
        "learningflow.cli.bench_sim_profile",
        "cProfile of a merging step, today's traffic stepping and the old one: top 10 functions by own time.",
    ),
    "sandbox": ("learningflow.cli.bench_sandbox", "Sandboxed reward call overhead vs plain Python (µs per call)."),
    "serve": ("learningflow.cli.bench_serve", "SSE p99 latency with 100 clients, PostgreSQL ingestion, run page."),
    "experiment": (
        "learningflow.cli.bench_experiment",
        "Experiment runs per hour on one and two worker processes (same tiny grid), table build time.",
    ),
    "train": ("learningflow.cli.bench_train", "PPO timesteps/s with 1 and 2 env processes, vs stock; eval episodes/s."),
}


def _command(module: str, doc: str):
    def command(json_output: bool = typer.Option(False, "--json", help="End with one flat JSON line.")) -> None:
        importlib.import_module(module).run(json_output)

    command.__doc__ = doc
    return command


for _name, (_module, _doc) in BENCHMARKS.items():
    app.command(name=_name)(_command(_module, _doc))
