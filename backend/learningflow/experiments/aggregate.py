"""Experiment tables from finished runs: means over seeds with 95% t-intervals, paired differences against the
baseline with a bootstrap interval, plain-words verdicts, learning curves and sample efficiency.

Pure functions of `RunResult`s (no database), so the statistics are tested against hand-computed values.
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass, field, replace
from functools import cache

import numpy as np
from scipy import stats

from learningflow.rl.presets import BASELINE_METHOD, PRESETS
from learningflow.sim.curriculum import DENSITIES
from learningflow.sim.outcomes import OUTCOMES

CONFIDENCE = 0.95
BOOTSTRAP_RESAMPLES = 1999  # enough for a 95% percentile interval; keeps a 1,000-run table well under 0.5 s
BOOTSTRAP_SEED = 0  # the same table every time it is built
SUCCESS_TARGET = 80.0  # % success on the target mix that counts as "learned" (sample efficiency)
MEAN_CI = "Mean over seeds, 95% CI by Student's t with n-1 degrees of freedom (the seeds' spread), clipped to 0-100"
DIFF_CI = (
    f"Mean paired difference (same seed) against {BASELINE_METHOD}, 95% bootstrap percentile CI over seeds "
    f"({BOOTSTRAP_RESAMPLES} resamples)"
)
HIGHER_IS_BETTER = {"success": True, "collision": False, "timeout": False}


@dataclass
class RunResult:
    """One run of an experiment as the tables need it; `cells` (density -> outcome -> %) once evaluated."""

    run_id: int
    name: str
    scenario: str
    method: str
    algorithm: str
    seed: int
    state: str
    error: str = ""
    cells: dict[str, dict[str, float]] | None = None
    budgets: dict[int, dict[str, dict[str, float]]] = field(default_factory=dict)  # budget -> its policy's cells
    curve: list[tuple[int, float]] = field(default_factory=list)  # (episodes trained, success % of that block)
    episodes_to_target: int | None = None  # first episode count with >= SUCCESS_TARGET % on the target mix

    @property
    def group(self) -> tuple[str, str, str]:
        return (self.scenario, self.method, self.algorithm)


def _alone(mean: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One seed: the value, and no interval (NaN bounds)."""
    nan = np.full_like(mean, np.nan)
    return mean, nan, nan


@cache
def t_quantile(dof: int) -> float:
    """Student's t quantile of the two-sided CONFIDENCE interval."""
    return float(stats.t.ppf(0.5 + CONFIDENCE / 2, dof))


def interval(values: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean and 95% t-interval along the last axis (n seeds); n = 1 gives no interval (NaN bounds)."""
    n, mean = values.shape[-1], values.mean(axis=-1)
    if n < 2:
        return _alone(mean)
    sem = values.std(axis=-1, ddof=1) / np.sqrt(n)
    half = t_quantile(n - 1) * sem  # sem 0 (identical seeds): a zero-width interval
    return mean, np.clip(mean - half, 0.0, 100.0), np.clip(mean + half, 0.0, 100.0)


def paired_interval(diffs: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean paired difference and its bootstrap 95% interval along the last axis (n seeds)."""
    n, mean = diffs.shape[-1], diffs.mean(axis=-1)
    if n < 2:
        return _alone(mean)
    if np.all(diffs == diffs[..., :1]):  # every resample is the same: the interval is the value itself
        return mean, mean.copy(), mean.copy()
    res = stats.bootstrap(
        (diffs,),
        np.mean,
        confidence_level=CONFIDENCE,
        n_resamples=BOOTSTRAP_RESAMPLES,
        method="percentile",
        axis=-1,
        vectorized=True,
        rng=np.random.default_rng(BOOTSTRAP_SEED),
    )
    return mean, res.confidence_interval.low, res.confidence_interval.high


def verdict(outcome: str, n: int, low: float, high: float) -> str:
    """Plain words for one paired difference: better, worse, or not distinguishable with n seeds."""
    if n == 0:
        return "no paired seeds yet"
    if n == 1:
        return "one seed: no confidence interval"
    if low == high == 0.0:
        return f"no difference on any of the {n} seeds"
    if low > 0 or high < 0:
        up = low > 0
        return "better" if up == HIGHER_IS_BETTER[outcome] else "worse"
    return f"not distinguishable with {n} seeds"


def _number(x: float) -> float | None:
    return None if np.isnan(x) else round(float(x), 2)


def _cells(means, lows, highs, densities: list[str]) -> dict:
    """{density: {outcome: {mean, low, high}}} from (densities x outcomes) arrays."""
    return {
        d: {
            o: {"mean": _number(means[i, j]), "low": _number(lows[i, j]), "high": _number(highs[i, j])}
            for j, o in enumerate(OUTCOMES)
        }
        for i, d in enumerate(densities)
    }


def matrix(result: RunResult, densities: list[str]) -> np.ndarray:
    """A run's evaluation as a (densities x outcomes) array of percentages."""
    return np.array([[result.cells[d][o] for o in OUTCOMES] for d in densities], dtype=float)


def excluded_reason(r: RunResult) -> str:
    """Why a finished run is not in the means ("" when it is, or is not finished yet)."""
    if r.state in ("failed", "stopped"):
        return f"{r.state}: {r.error}" if r.error else r.state
    if r.state == "done" and r.cells is None and r.error:
        return r.error
    return ""


def build_table(results: list[RunResult], densities: list[str] | None = None) -> dict:
    """Table I (rows = method per scenario, cells = densities x S/C/TO), paired differences against the
    baseline, excluded runs with their reasons, and how many runs are still on their way."""
    densities = list(densities or DENSITIES)
    included = [r for r in results if r.state == "done" and r.cells and all(d in r.cells for d in densities)]
    excluded = [r for r in results if excluded_reason(r)]
    counted = {r.run_id for r in included}
    groups: dict[tuple, list[RunResult]] = defaultdict(list)
    for r in included:
        groups[r.group].append(r)
    keys = sorted(groups, key=_order)
    rows = []
    for key in keys:
        members = sorted(groups[key], key=lambda r: r.seed)
        values = np.stack([matrix(r, densities) for r in members], axis=-1)  # densities x outcomes x seeds
        rows.append(_row(key, members, _cells(*interval(values), densities)))
    differences = []
    for key in keys:
        scenario, method, algorithm = key
        base = {r.seed: r for r in groups.get((scenario, BASELINE_METHOD, algorithm), [])}
        if method == BASELINE_METHOD or not base:
            continue
        pairs = [(r, base[r.seed]) for r in sorted(groups[key], key=lambda r: r.seed) if r.seed in base]
        if not pairs:
            continue
        diffs = np.stack([matrix(a, densities) - matrix(b, densities) for a, b in pairs], axis=-1)
        mean, low, high = paired_interval(diffs)
        cells = _cells(mean, low, high, densities)
        for d in densities:
            for o in OUTCOMES:
                c = cells[d][o]
                lo, hi = (c["low"], c["high"]) if c["low"] is not None else (np.nan, np.nan)
                c["verdict"] = verdict(o, len(pairs), lo, hi)
        differences.append(_row(key, [a for a, _ in pairs], cells))
    return {
        "densities": densities,
        "outcomes": list(OUTCOMES),
        "mean_ci": MEAN_CI,
        "diff_ci": DIFF_CI,
        "baseline": BASELINE_METHOD,
        "rows": rows,
        "differences": differences,
        "excluded": [
            {
                "run_id": r.run_id,
                "name": r.name,
                "scenario": r.scenario,
                "method": r.method,
                "algorithm": r.algorithm,
                "seed": r.seed,
                "state": r.state,
                "reason": excluded_reason(r),
            }
            for r in excluded
        ],
        "waiting": sum(1 for r in results if r.run_id not in counted and not excluded_reason(r)),
    }


def _order(key: tuple[str, str, str]) -> tuple:
    """Scenario, learner, then the paper's method order (vanilla first)."""
    scenario, method, algorithm = key
    return (scenario, algorithm, list(PRESETS).index(method) if method in PRESETS else len(PRESETS))


def _row(key: tuple[str, str, str], members: list[RunResult], cells: dict) -> dict:
    scenario, method, algorithm = key
    return {
        "scenario": scenario,
        "method": method,
        "label": PRESETS[method].label if method in PRESETS else method,
        "algorithm": algorithm,
        "seeds": [r.seed for r in members],
        "run_ids": [r.run_id for r in members],
        "n": len(members),
        "cells": cells,
    }


def learning_curves(results: list[RunResult]) -> list[dict]:
    """Success rate against episodes per (scenario, method, algorithm): the mean over the seeds that reached
    each point, with the t-interval band where two or more did."""
    groups: dict[tuple, list[RunResult]] = defaultdict(list)
    for r in results:
        if r.curve:
            groups[r.group].append(r)
    curves = []
    for (scenario, method, algorithm), members in sorted(groups.items(), key=lambda kv: _order(kv[0])):
        by_x: dict[int, list[float]] = defaultdict(list)
        for r in members:
            for x, y in r.curve:
                by_x[x].append(y)
        xs = sorted(by_x)
        points = [interval(np.array(by_x[x], dtype=float)) + (len(by_x[x]),) for x in xs]
        curves.append(
            {
                "scenario": scenario,
                "method": method,
                "label": PRESETS[method].label if method in PRESETS else method,
                "algorithm": algorithm,
                "episodes": xs,
                "mean": [_number(p[0]) for p in points],
                "low": [_number(p[1]) for p in points],
                "high": [_number(p[2]) for p in points],
                "seeds": [p[3] for p in points],
                "to_target": _to_target(members),
            }
        )
    return curves


def _to_target(members: list[RunResult]) -> dict:
    """Episodes to SUCCESS_TARGET % on the target mix: the mean over the runs that got there, and how many did."""
    reached = [r.episodes_to_target for r in members if r.episodes_to_target is not None]
    return {
        "target": SUCCESS_TARGET,
        "reached": len(reached),
        "runs": len(members),
        "mean_episodes": round(float(np.mean(reached)), 1) if reached else None,
    }


def episodes_to_target(outcomes: list[tuple[int, str]], window: int = 100) -> int | None:
    """The first training episode count at which the last `window` target-mix episodes reached
    SUCCESS_TARGET % success; `outcomes` are (episode index, outcome) of the target-mix episodes in order."""
    hits = np.array([o == "success" for _, o in outcomes], dtype=float)
    if len(hits) < window:
        return None
    rolling = np.convolve(hits, np.ones(window), "valid") / window * 100.0  # rolling[k]: episodes k .. k+window-1
    above = np.flatnonzero(rolling >= SUCCESS_TARGET)
    return int(outcomes[above[0] + window - 1][0]) + 1 if above.size else None


def budget_tables(results: list[RunResult], budgets: list[int], densities: list[str] | None = None) -> list[dict]:
    """Table I at each equal budget (every run's policy trained within that many episodes), smallest first."""
    tables = []
    for b in sorted(budgets):
        table = build_table([replace(r, cells=r.budgets.get(b)) for r in results], densities)
        paired = {(d["scenario"], d["method"], d["algorithm"]): d["cells"] for d in table["differences"]}
        for row in table["rows"]:  # each row carries its paired difference (None: the baseline, or no pairs)
            row["paired"] = paired.get((row["scenario"], row["method"], row["algorithm"]))
        tables.append({"budget": b, "table": table})
    return tables


def _first_budget(r: RunResult, budgets: list[int], density: str) -> int | None:
    """The smallest evaluated budget whose policy reached SUCCESS_TARGET % at `density` (None: none did)."""
    reached = [
        b for b in sorted(budgets) if r.budgets.get(b, {}).get(density, {}).get("success", 0.0) >= SUCCESS_TARGET
    ]
    return reached[0] if reached else None


def budget_to_target(results: list[RunResult], budgets: list[int], density: str = "high") -> list[dict]:
    """Per (scenario, method, learner): the smallest evaluated budget whose policy reached SUCCESS_TARGET % at
    `density`, for each seed (None: no budget did), and the mean over the seeds that got there."""
    groups: dict[tuple, list[RunResult]] = defaultdict(list)
    for r in results:
        if r.state == "done" and r.budgets:
            groups[r.group].append(r)
    rows = []
    for key in sorted(groups, key=_order):
        scenario, method, algorithm = key
        members = sorted(groups[key], key=lambda r: r.seed)
        firsts = [_first_budget(r, budgets, density) for r in members]
        reached = [b for b in firsts if b is not None]
        rows.append(
            {
                "scenario": scenario,
                "method": method,
                "label": PRESETS[method].label if method in PRESETS else method,
                "algorithm": algorithm,
                "density": density,
                "seeds": [r.seed for r in members],
                "first_budget": firsts,
                "reached": len(reached),
                "runs": len(members),
                "mean_budget": round(float(np.mean(reached)), 1) if reached else None,
            }
        )
    return rows
