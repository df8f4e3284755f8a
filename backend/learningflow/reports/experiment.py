"""An experiment as one data dict (its grid, evaluation seeds, every run's progress, Table I, the paired
differences, learning curves, curricula), shown by the experiment page and exported as JSON, Markdown, a
self-contained HTML file or a PDF with the run report's renderers."""

from __future__ import annotations

from sqlmodel import Session, col, select

from learningflow import __version__
from learningflow.experiments import aggregate, results
from learningflow.experiments.lifecycle import get_experiment
from learningflow.reports import export
from learningflow.rl.evaluation import seed_ranges
from learningflow.rl.presets import GRID_PRESETS
from learningflow.runs import TERMINAL_STATES
from learningflow.store.models import Experiment, RunState


def experiment_summary(experiment: Experiment, states: list[tuple[str, str, bool]]) -> dict:
    """The experiment's line in the list: its grid, its state and how far its runs are, from its runs'
    (state, error, evaluated)."""
    spec = experiment.spec
    preset = spec.get("preset")
    return {
        "id": experiment.id,
        "name": experiment.name,
        "created_by": experiment.created_by,
        "created_at": experiment.created_at.isoformat(),
        "preset": preset,
        "preset_label": GRID_PRESETS[preset].label if preset in GRID_PRESETS else "",
        "status": results.status(states),
        "runs": len(states),
        "finished": sum(1 for state, _, _ in states if state in TERMINAL_STATES),
        "evaluated": sum(1 for state, _, ev in states if ev and state == RunState.done),
        "excluded": sum(
            1
            for state, error, ev in states
            if state in (RunState.failed, RunState.stopped) or (state == RunState.done and error and not ev)
        ),
        "spec": spec,
    }


def list_experiments(session: Session) -> list[dict]:
    """Every experiment, newest first, with its state."""
    rows = session.exec(select(Experiment).order_by(col(Experiment.id).desc())).all()
    return [experiment_summary(e, results.run_states(session, e.id)) for e in rows]


def experiment_data(session: Session, experiment_id: int) -> dict:
    """Everything the experiment page and its reports show, as plain JSON types."""
    experiment = get_experiment(session, experiment_id)
    run_list = results.experiment_runs(session, experiment_id)
    run_results = results.run_results(session, run_list)
    evaluated = {r.run_id for r in run_results if r.cells is not None}
    spec = experiment.spec
    budgets = spec.get("budgets") or []  # experiments stored before budgets: the final policies only
    return {
        "generator": f"LearningFlow Studio {__version__}",
        "experiment": experiment_summary(experiment, [(r.state, r.error, r.cells is not None) for r in run_results]),
        "eval_seeds": [
            {"scenario": s, "density": d, "first": lo, "last": hi}
            for s, d, lo, hi in seed_ranges(spec["scenarios"], spec["eval_episodes"], spec["eval_seed"])
        ],
        "runs": [results.run_progress(run, run.id in evaluated) for run in run_list],
        "table": aggregate.build_table(run_results),
        "budgets": aggregate.budget_tables(run_results, budgets),
        "budget_to_target": aggregate.budget_to_target(run_results, budgets),
        "curves": aggregate.learning_curves(run_results),
        "curricula": results.curricula(session, run_list),
        "environments": results.environments(session, run_list),
        "success_target": aggregate.SUCCESS_TARGET,
    }


def to_html(data: dict) -> str:
    """The experiment as one self-contained HTML file (plotly, charts and styles inline)."""
    return export.to_html(data, "experiment_report.html")


def to_markdown(data: dict) -> str:
    return export.to_markdown(data, "experiment_report.md.j2")
