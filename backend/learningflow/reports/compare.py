"""Comparison reports: the report data of each chosen run (`export.report_data`), curves binned like the compare
page, and their evaluation S/C/TO matrices in one side-by-side table; rendered by the run report's exporters."""

from __future__ import annotations

from sqlmodel import Session

from learningflow import __version__, runs
from learningflow.reports import export
from learningflow.sim.curriculum import DENSITIES
from learningflow.store.models import Run

MAX_RUNS = 8  # runs in one comparison (page and reports)
COMPARE_POINTS = 600  # bins per curve of each run (page and reports)


def chosen_ids(run_ids: list[int]) -> list[int]:
    """The runs of a comparison in the order given, each once; rejects an empty or too large selection."""
    ids = list(dict.fromkeys(run_ids))
    if not ids:
        raise runs.WorkflowError(
            "no runs chosen: pick the runs to compare on the compare page, or pass them as ?runs=1&runs=2"
        )
    if len(ids) > MAX_RUNS:
        raise runs.WorkflowError(f"a comparison holds at most {MAX_RUNS} runs, {len(ids)} were chosen: drop some")
    return ids


def compare_data(session: Session, run_ids: list[int]) -> dict:
    """Everything a comparison report shows, as plain JSON types: one full run report per run."""
    ids = chosen_ids(run_ids)
    missing = [i for i in ids if session.get(Run, i) is None]
    if missing:
        listed = ", ".join(str(i) for i in missing)
        raise runs.NotFound(f"run {listed} does not exist: remove it from the comparison (runs={missing[0]})")
    reports = [export.report_data(session, i, COMPARE_POINTS) for i in ids]
    return {"generator": f"LearningFlow Studio {__version__}", "runs": reports, "evaluation": side_by_side(reports)}


def side_by_side(reports: list[dict]) -> dict:
    """The runs' stored evaluations in one table: a row per (run, scenario), S/C/TO per density of any run."""
    stored = [(r["run"], r["evaluation"]) for r in reports if r["evaluation"]]
    densities = [d for d in DENSITIES if any(d in ev["densities"] for _, ev in stored)]
    rows = []
    for run, ev in stored:
        for row in ev["rows"]:
            cells = dict(zip(ev["densities"], row["cells"], strict=True))
            rows.append(
                {
                    "run_id": run["id"],
                    "run_name": run["name"],
                    "scenario": row["scenario"],
                    "cells": [cells.get(d) for d in densities],
                    "algorithm": ev["algorithm"],
                    "episodes_per_cell": ev["episodes_per_cell"],
                }
            )
    return {"densities": densities, "rows": rows, "missing": [r["run"]["id"] for r in reports if not r["evaluation"]]}


def to_html(data: dict) -> str:
    """The comparison as one self-contained HTML file (plotly, charts and styles inline)."""
    return export.to_html(data, "compare_report.html")


def to_markdown(data: dict) -> str:
    """The comparison as Markdown (tables; the curves stay in the HTML and JSON reports)."""
    return export.to_markdown(data, "compare_report.md.j2")


def _learner(algorithm: str) -> str:
    """The key hyperparameters of a run's learner (they are the defaults of rl.settings.AlgoSettings)."""
    from learningflow.rl.settings import AlgoSettings

    a = AlgoSettings(algorithm=algorithm)
    rates = (
        f"lr actor {a.actor_lr:g} / critic {a.critic_lr:g}, entropy {a.ent_coef:g}"
        if algorithm in ("ppo", "a2c")
        else f"lr {a.learning_rate:g}"
    )
    return f"net {'-'.join(map(str, a.net_arch))}, gamma {a.gamma:g}, {rates}, batch {a.batch_size}"


CONFIG_ROWS = (
    ("Scenario", lambda r: r["scenario"]),
    ("Method", lambda r: r["method"]),
    ("Algorithm", lambda r: r["algorithm"]),
    ("Learner", lambda r: _learner(r["algorithm"])),
    ("Agent team", lambda r: "rule-based (no LLM)" if r["agent_team"] == "offline" else r["agent_team"]),
    ("Approval", lambda r: r["approval_mode"]),
    ("Budget (episodes)", lambda r: str(r["total_episodes"])),
    ("Stage N_C (episodes)", lambda r: str(r["stage_episodes"])),
    ("Reward every N_R (episodes)", lambda r: str(r["reward_interval"])),
    ("eps start / decay / floor", lambda r: "{start:g} / {decay:g} / {floor:g}".format(**r["eps_schedule"])),
    ("Seed", lambda r: str(r["seed"])),
)


def config_rows(views: list[dict]) -> list[dict]:
    """Each run's configuration side by side (views: reports.views.run_view): a row per setting, a value per run,
    and whether the runs differ in it (the page highlights those rows)."""
    rows = []
    for label, value in CONFIG_ROWS:
        values = [value(v) for v in views]
        rows.append({"label": label, "cells": values, "differs": len(set(values)) > 1})
    return rows
