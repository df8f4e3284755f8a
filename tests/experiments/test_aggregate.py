"""The experiment table's statistics against values computed by hand (t quantiles from tables)."""

from __future__ import annotations

import math

import pytest
from learningflow.experiments.aggregate import (
    RunResult,
    budget_tables,
    budget_to_target,
    build_table,
    episodes_to_target,
    learning_curves,
    verdict,
)

T_975 = {1: 12.7062, 2: 4.3027}  # Student's t, 97.5 % quantile, by degrees of freedom
DENSITIES = ["empty", "high"]


def result(run_id, method, seed, success, collision=None, *, scenario="merging", state="done", error="", cells=True):
    """A run whose evaluation is `success` % (and `collision` %, the rest timeout) in every density."""
    collision = 100 - success if collision is None else collision
    mix = {"success": success, "collision": collision, "timeout": 100 - success - collision}
    return RunResult(
        run_id=run_id,
        name=f"run {run_id}",
        scenario=scenario,
        method=method,
        algorithm="ppo",
        seed=seed,
        state=state,
        error=error,
        cells={d: dict(mix) for d in DENSITIES} if cells else None,
    )


def row_of(rows, method):
    return next(r for r in rows if r["method"] == method)


def test_means_and_t_intervals_over_seeds():
    table = build_table(
        [result(1, "vanilla", 0, 50), result(2, "vanilla", 1, 60), result(3, "vanilla", 2, 70)], DENSITIES
    )
    cell = row_of(table["rows"], "vanilla")["cells"]["high"]["success"]
    half = T_975[2] * 10 / math.sqrt(3)  # sd of 50, 60, 70 is 10
    assert cell["mean"] == 60.0
    assert cell["low"] == pytest.approx(60 - half, abs=0.01) and cell["high"] == pytest.approx(60 + half, abs=0.01)
    assert row_of(table["rows"], "vanilla")["seeds"] == [0, 1, 2] and table["mean_ci"].startswith("Mean over seeds")


def test_interval_is_clipped_to_percentages_and_zero_wide_for_identical_seeds():
    table = build_table(
        [result(1, "vanilla", 0, 80), result(2, "vanilla", 1, 90), result(3, "vanilla", 2, 100)]
        + [result(4, "learningflow", s, 70) for s in range(3)],
        DENSITIES,
    )
    high = row_of(table["rows"], "vanilla")["cells"]["empty"]["success"]
    assert high["low"] == pytest.approx(90 - T_975[2] * 10 / math.sqrt(3), abs=0.01) and high["high"] == 100.0
    same = row_of(table["rows"], "learningflow")["cells"]["empty"]["success"]
    assert same == {"mean": 70.0, "low": 70.0, "high": 70.0}


def test_one_seed_has_no_interval_and_says_so():
    table = build_table([result(1, "vanilla", 0, 60), result(2, "learningflow", 0, 80)], DENSITIES)
    cell = row_of(table["rows"], "vanilla")["cells"]["high"]["success"]
    assert cell == {"mean": 60.0, "low": None, "high": None}
    diff = table["differences"][0]["cells"]["high"]["success"]
    assert diff["mean"] == 20.0 and diff["low"] is None
    assert diff["verdict"] == "one seed: no confidence interval"


def test_paired_differences_bootstrap_and_verdicts():
    # learningflow beats vanilla by 10, 20 and 30 points on seeds 0, 1, 2 (and collides that much less).
    runs = [result(i + 1, "vanilla", s, 50, 50) for i, s in enumerate(range(3))]
    runs += [result(10 + s, "learningflow", s, 50 + d, 50 - d) for s, d in zip(range(3), (10, 20, 30), strict=True)]
    diff = build_table(runs, DENSITIES)["differences"][0]
    success, collision = diff["cells"]["high"]["success"], diff["cells"]["high"]["collision"]
    # Resampled means of {10, 20, 30} put 1/27 = 3.7 % of their mass on each extreme (10 and 30), more than
    # the 2.5 % tails: the percentile interval is [10, 30].
    assert success == {"mean": 20.0, "low": 10.0, "high": 30.0, "verdict": "better"}
    assert collision["mean"] == -20.0 and collision["verdict"] == "better"  # fewer collisions are better
    assert diff["n"] == 3 and diff["label"] == "LearningFlow"


def test_verdict_wording():
    assert verdict("success", 3, -10.0, 10.0) == "not distinguishable with 3 seeds"
    assert verdict("success", 3, -30.0, -10.0) == "worse"
    assert verdict("collision", 3, 10.0, 30.0) == "worse"
    assert verdict("timeout", 4, -30.0, -1.0) == "better"
    assert verdict("success", 5, 0.0, 0.0) == "no difference on any of the 5 seeds"
    assert verdict("success", 1, math.nan, math.nan) == "one seed: no confidence interval"


def test_identical_differences():
    runs = [result(s + 1, "vanilla", s, 60) for s in range(3)] + [
        result(s + 9, "learningflow", s, 60) for s in range(3)
    ]
    cell = build_table(runs, DENSITIES)["differences"][0]["cells"]["empty"]["success"]
    assert cell == {"mean": 0.0, "low": 0.0, "high": 0.0, "verdict": "no difference on any of the 3 seeds"}
    runs = [result(s + 1, "vanilla", s, 60) for s in range(3)] + [
        result(s + 9, "learningflow", s, 65) for s in range(3)
    ]
    cell = build_table(runs, DENSITIES)["differences"][0]["cells"]["empty"]["success"]
    assert cell == {"mean": 5.0, "low": 5.0, "high": 5.0, "verdict": "better"}


def test_failed_runs_are_excluded_with_their_reason_and_pairs_only_share_seeds():
    runs = [result(1, "vanilla", 0, 40), result(2, "vanilla", 1, 60)]
    runs += [result(3, "learningflow", 0, 70), result(4, "learningflow", 1, 0, state="failed", error="stage 2 failed")]
    runs += [result(5, "learningflow", 2, 0, state="training", cells=False)]
    table = build_table(runs, DENSITIES)
    assert row_of(table["rows"], "learningflow")["n"] == 1 and row_of(table["rows"], "learningflow")["seeds"] == [0]
    assert table["excluded"] == [
        {
            "run_id": 4,
            "name": "run 4",
            "scenario": "merging",
            "method": "learningflow",
            "algorithm": "ppo",
            "seed": 1,
            "state": "failed",
            "reason": "failed: stage 2 failed",
        }
    ]
    assert table["waiting"] == 1  # the run still training
    diff = table["differences"][0]
    assert diff["n"] == 1 and diff["cells"]["high"]["success"]["mean"] == 30.0  # seed 0 only: 70 - 40


def test_rows_follow_the_papers_method_order_per_scenario():
    runs = [result(1, "learningflow", 0, 50, scenario="overtaking"), result(2, "vanilla", 0, 50)]
    runs += [result(3, "learningflow", 0, 50), result(4, "autoreward_iter0", 0, 50)]
    rows = build_table(runs, DENSITIES)["rows"]
    assert [(r["scenario"], r["method"]) for r in rows] == [
        ("merging", "vanilla"),
        ("merging", "learningflow"),
        ("merging", "autoreward_iter0"),
        ("overtaking", "learningflow"),
    ]


def test_learning_curves_mean_and_band_over_seeds():
    a, b = result(1, "vanilla", 0, 50), result(2, "vanilla", 1, 50)
    a.curve, b.curve = [(100, 50.0), (200, 70.0)], [(100, 70.0), (200, 90.0), (300, 95.0)]
    a.episodes_to_target, b.episodes_to_target = None, 180
    (curve,) = learning_curves([a, b])
    assert curve["episodes"] == [100, 200, 300] and curve["mean"] == [60.0, 80.0, 95.0]
    half = T_975[1] * math.sqrt(200) / math.sqrt(2)  # two seeds 20 apart: sd sqrt(200)
    assert curve["low"][0] == pytest.approx(max(0.0, 60 - half), abs=0.01) and curve["high"][0] == 100.0
    assert curve["low"][2] is None and curve["seeds"] == [2, 2, 1]  # one seed reached 300 episodes: no band
    assert curve["to_target"] == {"target": 80.0, "reached": 1, "runs": 2, "mean_episodes": 180.0}


def test_episodes_to_target_uses_the_last_hundred_target_mix_episodes():
    outcomes = [(i, "collision") for i in range(100)] + [(i, "success") for i in range(100, 300)]
    assert episodes_to_target(outcomes) == 180  # episodes 80..179: 80 successes out of 100
    spaced = [(2 * i, o) for i, (_, o) in enumerate(outcomes)]  # target-mix episodes are every other one
    assert episodes_to_target(spaced) == 2 * 179 + 1
    assert episodes_to_target([(i, "success") for i in range(99)]) is None  # fewer than a window
    assert episodes_to_target([(i, "timeout") for i in range(500)]) is None


def with_budgets(r: RunResult, by_budget: dict[int, int]) -> RunResult:
    """The run with a policy of `by_budget[b]` % success (the rest collisions) in every density at budget b."""
    r.budgets = {
        b: {d: {"success": v, "collision": 100 - v, "timeout": 0} for d in DENSITIES} for b, v in by_budget.items()
    }
    return r


def test_budget_tables_pair_each_budgets_policies_by_seed():
    results = [
        with_budgets(result(1, "vanilla", 0, 90), {500: 60, 1000: 80}),
        with_budgets(result(2, "vanilla", 1, 90), {500: 70, 1000: 90}),
        with_budgets(result(3, "learningflow", 0, 90), {500: 70, 1000: 80}),
        with_budgets(result(4, "learningflow", 1, 90), {500: 90}),  # its 1000 not evaluated yet
    ]
    small, large = budget_tables(results, [1000, 500], DENSITIES)
    assert (small["budget"], large["budget"]) == (500, 1000)
    lf = row_of(small["table"]["rows"], "learningflow")
    assert lf["cells"]["high"]["success"]["mean"] == 80.0 and lf["paired"]["high"]["success"]["mean"] == 15.0
    assert row_of(small["table"]["rows"], "vanilla")["paired"] is None  # the baseline has no pair
    assert row_of(large["table"]["rows"], "learningflow")["n"] == 1 and large["table"]["waiting"] == 1


def test_budget_to_target_is_the_first_budget_reaching_eighty_percent_at_high_density():
    results = [
        with_budgets(result(1, "vanilla", 0, 90), {500: 60, 1000: 80, 2000: 95}),
        with_budgets(result(2, "vanilla", 1, 90), {500: 70, 1000: 75, 2000: 79}),
        with_budgets(result(3, "learningflow", 0, 90), {500: 85, 1000: 70, 2000: 90}),
    ]
    rows = {r["method"]: r for r in budget_to_target(results, [500, 1000, 2000])}
    assert rows["vanilla"]["first_budget"] == [1000, None] and rows["vanilla"]["mean_budget"] == 1000.0
    assert (rows["vanilla"]["reached"], rows["vanilla"]["runs"]) == (1, 2)
    assert rows["learningflow"]["first_budget"] == [500]  # the first budget that got there, even if a later one fell
