"""`learningflow bench NAME`: benchmarks that print numbers (with --json, a last line of flat JSON)."""

from __future__ import annotations

import importlib

import typer

app = typer.Typer(help="Benchmarks: print a table; with --json the last line is one flat JSON object.")

# name -> module with `run(json_output: bool) -> dict`
BENCHMARKS = {
    "page": "learningflow.reports.bench",  # run page of a 200k-episode run (run_page_ms_200k)
    "sim": "learningflow.cli.bench_sim",
    "sandbox": "learningflow.cli.bench_sandbox",
    "serve": "learningflow.cli.bench_serve",  # SSE p99 under 100 clients, PostgreSQL ingest, run page
    "train": "learningflow.cli.bench_train",
}


def _command(name: str, module: str):
    def command(json_output: bool = typer.Option(False, "--json", help="End with one flat JSON line.")) -> None:
        importlib.import_module(module).run(json_output)

    command.__doc__ = f"Run the {name} benchmark."
    return command


for _name, _module in BENCHMARKS.items():
    app.command(name=_name)(_command(_name, _module))
