"""Every `learningflow bench NAME --json` runs to the end and its last line holds the figures the issues name.

Slow (each takes about a minute and wants the whole machine): run with `pytest -m slow tests/benchmarks`.
The figures themselves are recorded in docs/benchmarks.md, never asserted here.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

KEYS = {
    "train": {
        "scaling_2v1",
        "ratio_vs_stock",
        "eval_episodes_s",
        "env_scaling_2v1",
        "ppo_merging_high_1env_steps_s",
        "ratio_ppo_merging_vs_legacy",
        "ratio_eval_vs_legacy",
    },
    "serve": {"sse_p99_ms", "ingest_episodes_per_s", "run_page_ms_200k"},
    "sim": {"ratio_mpc_overhead", "ratio_vs_stock_merge", "ratio_vs_current_merging_high", "mpc_sqp_mean_ms"},
    "sim-profile": {"step_ms_current", "step_ms_legacy", "ratio_step_legacy_over_current"},
    "sandbox": {"edit_check_ms_p50", "approve_edit_ms_p50", "os_isolation_overhead_us"},
    "page": {"run_page_ms_200k", "cold_run_page_ms", "cold_compare_page_ms", "run_page_bytes", "runs_list_ms_10k"},
    "experiment": {
        "experiment_runs_per_hour_1worker",
        "experiment_runs_per_hour_2workers",
        "experiment_scaling_2v1",
        "aggregate_ms_1000_runs",
    },
}


@pytest.mark.slow
@pytest.mark.timeout(900)
@pytest.mark.parametrize("name", sorted(KEYS))
def test_benchmark_prints_its_figures_as_json(name, tmp_path):
    env = {**os.environ, "LEARNINGFLOW_DATA_DIR": str(tmp_path)}
    done = subprocess.run(
        [sys.executable, "-m", "learningflow.cli.main", "bench", name, "--json"],
        capture_output=True,
        text=True,
        env=env,
        timeout=880,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    figures = json.loads(done.stdout.strip().splitlines()[-1])
    assert KEYS[name] <= set(figures), sorted(figures)
    assert all(not isinstance(v, dict | list) for v in figures.values())  # one flat object


def test_the_aggregation_figure_builds_the_tables_of_synthetic_runs():
    """Fast, so the synthetic runs of `bench experiment` keep up with RunResult (its budgets field once took the
    curve positionally, and only the slow benchmark run noticed)."""
    from learningflow.cli.bench_experiment import aggregate_ms

    assert aggregate_ms(runs=40, repeats=1) > 0
