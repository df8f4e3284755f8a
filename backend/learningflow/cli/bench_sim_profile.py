"""`learningflow bench sim-profile`: where a merging step's time goes, today's stepping and main's old one.

cProfile over STEPS random-action steps of merging at high/random with the MPC (after a warm-up), for the
stepping in use and for the one before issue 15 (`bench_sim_legacy`); the top 10 functions by own time as a
share of the step time, and the profiled ms per step (profiling inflates Python-heavy code alike on both).
Run: `learningflow bench sim-profile [--json]`.
"""

from __future__ import annotations

import cProfile
import json
import pstats
import time

import numpy as np

from learningflow.sim.scenarios import make_unwrapped

STEPS = 300
CELL = "high/random"
TOP = 10


def _profile(env) -> tuple[float, float, list[tuple[str, float, float]]]:
    """(wall ms/step unprofiled, profiled ms/step, top functions as (name, own %, cumulative %))."""
    rng = np.random.default_rng(0)

    def run(n: int) -> None:
        for i in range(n):
            _, _, terminated, truncated, _ = env.step(rng.integers([5, 5, 3]))
            if terminated or truncated:
                env.reset(seed=i)

    env.reset(seed=0)
    run(20)
    t0 = time.perf_counter()
    run(STEPS)
    wall_ms = 1e3 * (time.perf_counter() - t0) / STEPS
    profiler = cProfile.Profile()
    profiler.runcall(run, STEPS)
    stats = pstats.Stats(profiler)
    total = stats.total_tt
    rows = []
    for (path, line, name), (_, _, tottime, cumtime, _) in stats.stats.items():  # type: ignore[attr-defined]
        short = path.rsplit("site-packages/", 1)[-1].rsplit("backend/", 1)[-1]
        rows.append((f"{short}:{line}({name})", 100 * tottime / total, 100 * cumtime / total))
    rows.sort(key=lambda r: -r[1])
    return wall_ms, 1e3 * total / STEPS, rows[:TOP]


def run(json_output: bool = False) -> dict:
    from learningflow.cli.bench_sim_legacy import LEGACY_ENVS

    out: dict = {"steps": STEPS, "cell": CELL}
    for label, env in (
        ("current", make_unwrapped("merging", cell=CELL)),
        ("legacy", LEGACY_ENVS["merging"](cell=CELL)),
    ):
        wall_ms, profiled_ms, top = _profile(env)
        out[f"step_ms_{label}"] = round(wall_ms, 3)
        out[f"profiled_step_ms_{label}"] = round(profiled_ms, 3)
        print(f"\n{label} stepping: {wall_ms:.2f} ms/step ({profiled_ms:.2f} profiled), top {TOP} by own time")
        print(f"{'own %':>6} {'cum %':>6}  function")
        for name, own, cum in top:
            print(f"{own:6.1f} {cum:6.1f}  {name}")
        out[f"top_function_{label}"] = top[0][0]
        out[f"top_function_share_pct_{label}"] = round(top[0][1], 1)
    out["ratio_step_legacy_over_current"] = round(out["step_ms_legacy"] / out["step_ms_current"], 3)
    if json_output:
        print(json.dumps(out))
    return out


if __name__ == "__main__":
    import sys

    run("--json" in sys.argv[1:])
