"""What an experiment's runs have produced so far, read from the store: each run's evaluation on its own
scenario, its learning curve (rollup blocks), target-mix episodes for sample efficiency, and the curricula
and reward revisions of the agents' runs."""

from __future__ import annotations

import json
from collections import defaultdict

from sqlmodel import Session, col, func, select

from learningflow.experiments.aggregate import RunResult, episodes_to_target
from learningflow.reward import code_hash
from learningflow.rl.presets import get_preset
from learningflow.rl.provenance import describe
from learningflow.runs import TERMINAL_STATES
from learningflow.store import rollup
from learningflow.store.models import (
    Checkpoint,
    Episode,
    EpisodeRollup,
    Evaluation,
    Proposal,
    ProposalStatus,
    Run,
    RunState,
)

TARGET_MIX_MOTION = "random"  # the target task mix: every density, random motion (rl.curriculum.target_mix)
LIVING = frozenset({RunState.planning, RunState.training, RunState.evaluating})


def experiment_runs(session: Session, experiment_id: int) -> list[Run]:
    return list(session.exec(select(Run).where(Run.experiment_id == experiment_id).order_by(Run.id)).all())


def latest_evaluations(session: Session, run_ids: list[int]) -> dict[int, dict[int | None, Evaluation]]:
    """The newest evaluation of each run per budget (None: evaluations asked for by hand)."""
    if not run_ids:
        return {}
    newest = (
        select(func.max(Evaluation.id))
        .where(col(Evaluation.run_id).in_(run_ids))
        .group_by(Evaluation.run_id, Evaluation.budget)
    )
    found: dict[int, dict[int | None, Evaluation]] = defaultdict(dict)
    for e in session.exec(select(Evaluation).where(col(Evaluation.id).in_(newest))).all():
        found[e.run_id][e.budget] = e
    return found


def eval_cells(evaluation: Evaluation, scenario: str) -> dict[str, dict[str, float]]:
    """density -> outcome -> % of the evaluation's cells on `scenario`."""
    return {
        c["density"]: {o: 100.0 * c[o] / c["episodes"] for o in ("success", "collision", "timeout")}
        for c in evaluation.cells
        if c["scenario"] == scenario and c["episodes"]
    }


def _curves(session: Session, run_list: list[Run]) -> dict[int, list[tuple[int, float]]]:
    """Success % of each run's rollup blocks, at the episode count where the block ends: every full block,
    and the last one of a run that ended (so the seeds of one budget meet at the same points)."""
    ended = {r.id for r in run_list if r.state in TERMINAL_STATES}
    rows = session.exec(
        select(EpisodeRollup.run_id, EpisodeRollup.block, EpisodeRollup.count, EpisodeRollup.success)
        .where(col(EpisodeRollup.run_id).in_([r.id for r in run_list]))
        .order_by(EpisodeRollup.run_id, EpisodeRollup.block)
    ).all()
    curves: dict[int, list[tuple[int, float]]] = defaultdict(list)
    for run_id, block, count, success in rows:
        if count and (count == rollup.WIDTH or run_id in ended):
            curves[run_id].append((block * rollup.WIDTH + count, 100.0 * success / count))
    return curves


def _target_mix_outcomes(session: Session, run_ids: list[int]) -> dict[int, list[tuple[int, str]]]:
    rows = session.exec(
        select(Episode.run_id, Episode.index, Episode.outcome)
        .where(col(Episode.run_id).in_(run_ids), col(Episode.cell).like(f"%/{TARGET_MIX_MOTION}"))
        .order_by(Episode.run_id, Episode.index)
    ).all()
    found: dict[int, list[tuple[int, str]]] = defaultdict(list)
    for run_id, index, outcome in rows:
        found[run_id].append((index, outcome))
    return found


def run_results(session: Session, run_list: list[Run]) -> list[RunResult]:
    """Every run as the aggregation needs it (cells only once evaluated: the final policy, and each budget's)."""
    ids = [r.id for r in run_list]
    evaluations = latest_evaluations(session, ids)
    curves, target = _curves(session, run_list), _target_mix_outcomes(session, ids)
    results = []
    for run in run_list:
        by_budget = evaluations.get(run.id, {}) if run.state == RunState.done else {}
        budgets = {b: eval_cells(e, run.scenario) for b, e in by_budget.items() if b is not None}
        # the final policy: the total budget's, or (runs evaluated before budgets) the newest one asked for by hand
        cells = budgets.get(run.total_episodes) or (
            eval_cells(by_budget[None], run.scenario) if None in by_budget else None
        )
        results.append(
            RunResult(
                run_id=run.id,
                name=run.name,
                scenario=run.scenario,
                method=run.method,
                algorithm=run.algorithm,
                seed=run.seed,
                state=run.state,
                error=run.error,
                cells=cells or None,
                budgets={b: c for b, c in budgets.items() if c},
                curve=curves.get(run.id, []),
                episodes_to_target=episodes_to_target(target.get(run.id, [])),
            )
        )
    return results


def run_progress(run: Run, evaluated: bool) -> dict:
    """One run's line on the experiment page."""
    return {
        "id": run.id,
        "name": run.name,
        "scenario": run.scenario,
        "method": run.method,
        "algorithm": run.algorithm,
        "seed": run.seed,
        "state": run.state,
        "error": run.error,
        "episodes_done": run.episodes_done,
        "total_episodes": run.total_episodes,
        "evaluated": evaluated,
    }


def status(runs: list[tuple[str, str, bool]]) -> str:
    """The experiment's state from its runs' (state, error, evaluated): running, awaiting review, paused,
    stopped or done. A run done but not yet evaluated (and not failed at it) still counts as running."""
    states = {state for state, _, _ in runs}
    unevaluated = any(state == RunState.done and not error and not evaluated for state, error, evaluated in runs)
    if states & LIVING or unevaluated:
        return "running"
    if RunState.awaiting_review in states:
        return "awaiting review"
    if RunState.paused in states:
        return "paused"
    if states <= TERMINAL_STATES and RunState.stopped in states:
        return "stopped"
    return "done"


def run_states(session: Session, experiment_id: int) -> list[tuple[str, str, bool]]:
    """(state, error, evaluated) of every run of the experiment, for `status` without the tables."""
    evaluated = select(Evaluation.run_id).where(col(Evaluation.run_id) == col(Run.id)).exists()
    rows = session.exec(select(Run.state, Run.error, evaluated).where(Run.experiment_id == experiment_id)).all()
    return [(state, error, bool(ev)) for state, error, ev in rows]


def curricula(session: Session, run_list: list[Run]) -> list[dict]:
    """For each agents' run: the approved stages in order (cell, whether the reward changed, the proposal)."""
    agent_runs = {r.id: r for r in run_list if get_preset(r.method).agents}
    rows = session.exec(
        select(Proposal)
        .where(col(Proposal.run_id).in_(list(agent_runs)), Proposal.status == ProposalStatus.approved)
        .order_by(Proposal.run_id, Proposal.stage_index)
    ).all()
    stages: dict[int, list[dict]] = defaultdict(list)
    for p in rows:
        stages[p.run_id].append(
            {
                "stage_index": p.stage_index,
                "cell": p.curriculum_cell,
                "proposal_id": p.id,
                "reward_changed": code_hash(p.reward_code) != code_hash(p.base_reward_code),
            }
        )
    return [
        {"run_id": rid, "name": run.name, "scenario": run.scenario, "seed": run.seed, "stages": stages.get(rid, [])}
        for rid, run in agent_runs.items()
    ]


def environments(session: Session, run_list: list[Run]) -> list[dict]:
    """Each numeric stack the runs' checkpoints were trained under (rl.provenance), with the runs that used it,
    most checkpoints first; checkpoints written before it was kept form one group whose environment is None."""
    rows = session.exec(
        select(Checkpoint.run_id, Checkpoint.environment).where(col(Checkpoint.run_id).in_([r.id for r in run_list]))
    ).all()
    groups: dict[str, dict] = {}
    for run_id, env in rows:
        key = json.dumps(env, sort_keys=True)
        group = groups.setdefault(key, {"environment": env, "runs": set(), "checkpoints": 0})
        group["runs"].add(run_id)
        group["checkpoints"] += 1
    ordered = sorted(groups.values(), key=lambda g: (g["environment"] is None, -g["checkpoints"]))
    return [
        {
            "label": describe(g["environment"]) if g["environment"] is not None else "not recorded",
            "runs": sorted(g["runs"]),
            "checkpoints": g["checkpoints"],
        }
        for g in ordered
    ]


def trained_with(environments: list[dict]) -> str:
    """The reports' "Trained with" line in words (Markdown and terminal; the HTML page marks up the same words):
    the one numeric stack, or each with its runs, which do not reproduce each other bit for bit."""
    if not environments:
        return "no checkpoint yet"
    if len(environments) == 1:
        return f"{environments[0]['label']} (every checkpoint)"
    stacks = "; ".join(f"{e['label']} (runs {', '.join(map(str, e['runs']))})" for e in environments)
    return (
        f"{len(environments)} numeric stacks, so runs trained under different ones do not reproduce each other "
        f"bit for bit: {stacks}"
    )
