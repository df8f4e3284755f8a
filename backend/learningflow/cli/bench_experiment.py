"""`learningflow bench experiment`: experiment throughput on one and two worker processes, and the cost of
building the table.

- `experiment_runs_per_hour_1worker` / `_2workers`: the same tiny grid (vanilla, merging, `RUNS` seeds,
  `EPISODES` episodes, evaluated with `EVAL_EPISODES` per cell) trained and evaluated to the end by one worker
  process and then by two, each run with one environment process (`n_envs=1`), in a throw-away
  embedded data dir (SQLite, filesystem broker); `experiment_scaling_2v1` is their ratio, inside one invocation.
- `aggregate_ms_1000_runs`: building Table I, the paired differences and the learning curves of 1,000 finished
  synthetic runs (5 methods x 2 scenarios x 100 seeds, 15 curve points each), best of 5, in memory.
"""

from __future__ import annotations

import json
import random
import tempfile
import time
from pathlib import Path

from learningflow.cli.bench_page import _fresh_data_dir

RUNS = 4  # runs of the tiny grid (seeds)
EPISODES = 20  # training episodes per run
STAGE_EPISODES = 10
EVAL_EPISODES = 3  # per cell, 4 cells per run


def _grid_wall_s(workers: int, data_dir: Path) -> float:
    """Seconds from creating the tiny experiment to its last evaluation, with `workers` worker processes."""
    from learningflow.cli import experiment as cli_experiment
    from learningflow.cli.embedded import migrate
    from learningflow.cli.local_processes import stop_processes
    from learningflow.experiments.lifecycle import create_experiment
    from learningflow.experiments.results import run_states, status
    from learningflow.queue import CeleryDispatcher
    from learningflow.queue.app import get_celery
    from learningflow.schemas import ExperimentCreate
    from learningflow.store.db import session_scope

    with _fresh_data_dir(data_dir):
        get_celery.cache_clear()  # the broker folders of this data dir
        migrate()
        spec = ExperimentCreate(
            name=f"bench {workers} workers",
            scenarios=["merging"],
            methods=["vanilla"],
            seeds=list(range(RUNS)),
            total_episodes=EPISODES,
            stage_episodes=STAGE_EPISODES,
            eval_episodes=EVAL_EPISODES,
            n_envs=1,
        )
        procs = cli_experiment.workers(workers)
        try:
            time.sleep(5)  # the workers import torch and connect before the clock starts
            start = time.monotonic()
            experiment = create_experiment(spec, "bench", CeleryDispatcher())
            while True:
                with session_scope() as session:
                    if status(run_states(session, experiment.id)) in ("done", "stopped"):
                        return time.monotonic() - start
                time.sleep(0.5)
        finally:
            stop_processes(procs)
            get_celery.cache_clear()


def aggregate_ms(runs: int = 1000, repeats: int = 5) -> float:
    """Best of `repeats`: Table I, differences and curves of `runs` synthetic finished runs, in ms."""
    from learningflow.experiments.aggregate import RunResult, build_table, learning_curves
    from learningflow.rl.presets import METHODS
    from learningflow.sim.curriculum import DENSITIES

    rng = random.Random(0)
    seeds = runs // (len(METHODS) * 2)
    results = []
    for i, (scenario, method, seed) in enumerate(
        (s, m, k) for s in ("merging", "overtaking") for m in METHODS for k in range(seeds)
    ):
        cells = {}
        for d in DENSITIES:
            success = rng.uniform(40, 100)
            collision = rng.uniform(0, 100 - success)
            cells[d] = {"success": success, "collision": collision, "timeout": 100 - success - collision}
        curve = [(100 * (b + 1), rng.uniform(0, 100)) for b in range(15)]
        results.append(
            RunResult(
                i, f"r{i}", scenario, method, "ppo", seed, "done", cells=cells, curve=curve, episodes_to_target=800
            )
        )
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        build_table(results)
        learning_curves(results)
        best = min(best, time.perf_counter() - start)
    return best * 1000


def run(json_output: bool = False) -> dict:
    """`learningflow bench experiment`: the figures as a table, or one flat JSON line with --json."""
    with tempfile.TemporaryDirectory(prefix="lf-bench-experiment-") as tmp:
        one = _grid_wall_s(1, Path(tmp) / "one")
        two = _grid_wall_s(2, Path(tmp) / "two")
    result = {
        "experiment_runs_per_hour_1worker": round(RUNS * 3600 / one, 1),
        "experiment_runs_per_hour_2workers": round(RUNS * 3600 / two, 1),
        "experiment_scaling_2v1": round(one / two, 3),
        "experiment_wall_s_1worker": round(one, 1),
        "experiment_wall_s_2workers": round(two, 1),
        "aggregate_ms_1000_runs": round(aggregate_ms(), 1),
        "grid_runs": RUNS,
        "grid_episodes_per_run": EPISODES,
    }
    if json_output:
        print(json.dumps(result))
    else:
        for key, value in result.items():
            print(f"{key:36} {value}")
    return result
