"""`learningflow bench sim`: env throughput with and without the MPC, vs stock highway-env,
and MPC solve times per solver. All configurations are measured interleaved in one run.

Run: `learningflow bench sim [--json]` or `python -m learningflow.cli.bench_sim [--json]`.
"""

from __future__ import annotations

import json
import sys
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field

import gymnasium as gym
import numpy as np

from learningflow.sim.mpc.controller import MPCStats
from learningflow.sim.mpc.solvers import MPCSolver
from learningflow.sim.scenarios import make_unwrapped

HIGH = "high/random"  # benchmark cell: most vehicles, every driving style


@dataclass
class Subject:
    """One configuration being timed: an env, a random-action sampler, accumulated time."""

    name: str
    env: gym.Env
    sample: Callable[[np.random.Generator], object]
    steps: int = 0
    seconds: float = 0.0  # wall clock
    cpu_seconds: float = 0.0  # this thread's CPU time (robust to other processes' load)
    episodes: int = 0
    rng: np.random.Generator = field(default_factory=lambda: np.random.default_rng(0))

    def run(self, n: int) -> None:
        """n env steps with random actions (resets on episode end are timed too)."""
        env, t0, c0 = self.env, time.perf_counter(), time.thread_time()
        for _ in range(n):
            _, _, terminated, truncated, _ = env.step(self.sample(self.rng))
            if terminated or truncated:
                self.episodes += 1
                env.reset(seed=1000 + self.episodes)
        self.seconds += time.perf_counter() - t0
        self.cpu_seconds += time.thread_time() - c0
        self.steps += n

    def warm_up(self, n: int) -> None:
        """n untimed steps: one-off costs (numba loading its compiled kernels, first solves) stay out of the rates."""
        self.run(n)
        self.steps, self.seconds, self.cpu_seconds = 0, 0.0, 0.0

    @property
    def rate(self) -> float:
        return self.steps / self.seconds if self.seconds else 0.0

    @property
    def cpu_rate(self) -> float:
        return self.steps / self.cpu_seconds if self.cpu_seconds else 0.0


def _ours(scenario: str, **config) -> gym.Env:
    env = make_unwrapped(scenario, config=config or None, cell=HIGH)
    env.reset(seed=1000)
    return env


def _legacy(scenario: str, **config) -> gym.Env:
    """The scenario with the traffic stepping main had before issue 15 (bench only)."""
    from learningflow.cli.bench_sim_legacy import LEGACY_ENVS

    env = LEGACY_ENVS[scenario](config=config or None, cell=HIGH)
    env.reset(seed=1000)
    return env


def _stock(env_id: str) -> gym.Env:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        env = gym.make(env_id).unwrapped  # default config: 15 Hz simulation, 1 Hz policy
    env.reset(seed=1000)
    return env


def _multi(rng: np.random.Generator):
    return rng.integers([5, 5, 3])


def _discrete(rng: np.random.Generator):
    return int(rng.integers(5))


class ParamRecorder:
    """Wraps a solver and keeps a sample of the parameter vectors it was called with."""

    def __init__(self, solver: MPCSolver, every: int = 7, keep: int = 400) -> None:
        self.solver, self.every, self.keep = solver, every, keep
        self.params: list[np.ndarray] = []
        self._n = 0
        self._solve = solver.solve
        solver.solve = self  # type: ignore[method-assign]

    def __call__(self, params, w0):
        self._n += 1
        if self._n % self.every == 0 and len(self.params) < self.keep:
            self.params.append(np.array(params))
        return self._solve(params, w0)


def cost_gap(params: list[np.ndarray], sqp: MPCSolver, ipopt: MPCSolver) -> dict[str, float]:
    """Relative objective gap (SQP - IPOPT) / IPOPT in %, both from a zero initial guess."""
    gaps = []
    w0 = np.zeros(sqp.problem.n_w)
    for p in params:
        a, b = sqp.solve(p, w0), ipopt.solve(p, w0)
        if a.success and b.success:
            gaps.append(100.0 * (a.cost - b.cost) / max(abs(b.cost), 1e-9))
    g = np.asarray(gaps) if gaps else np.zeros(1)
    return {
        "sqp_cost_gap_pct_mean": float(g.mean()),
        "sqp_cost_gap_pct_max": float(g.max()),
        "sqp_cost_gap_states": len(gaps),
    }


def _merge_stats(stats: list[MPCStats]) -> MPCStats:
    out = MPCStats()
    for s in stats:
        out.solves += s.solves
        out.fallbacks += s.fallbacks
        out.solve_seconds += s.solve_seconds
        out.solve_cpu_seconds += s.solve_cpu_seconds
    return out


def measure(rounds: int = 16, steps: int = 12) -> dict:
    """Build every subject, then time them round-robin so machine load hits all alike."""
    subjects = [
        Subject("merging_mpc", _ours("merging"), _multi),
        Subject("merging_mpc_legacy", _legacy("merging"), _multi),
        Subject("merging_highway", _ours("merging", low_level="highway"), _multi),
        Subject("overtaking_mpc", _ours("overtaking"), _multi),
        Subject("overtaking_highway", _ours("overtaking", low_level="highway"), _multi),
        Subject("merging_ipopt", _ours("merging", mpc={"solver": "ipopt"}), _multi),
        Subject("overtaking_ipopt", _ours("overtaking", mpc={"solver": "ipopt"}), _multi),
        Subject("stock_merge", _stock("merge-v0"), _discrete),
        Subject("stock_highway_fast", _stock("highway-fast-v0"), _discrete),
    ]
    by = {s.name: s for s in subjects}
    for s in subjects:
        s.warm_up(steps)
    for s in subjects:  # drop build-time and warm-up solves from the statistics, keep the solvers warm
        ctl = getattr(s.env, "controller", None)
        if ctl is not None:
            ctl.stats = MPCStats()
    recorder = ParamRecorder(by["merging_mpc"].env.controller.solver)
    for _ in range(rounds):
        for s in subjects:
            s.run(steps)
    recorder.solver.solve = recorder._solve  # unwrap

    out: dict = {
        "rounds": rounds,
        "steps_per_round": steps,
        "cell": HIGH,
        "jit_sqp": bool(by["merging_mpc"].env.controller.solver.jit),
        "jit_ipopt": bool(by["merging_ipopt"].env.controller.solver.jit),
    }
    for s in subjects:
        out[f"steps_per_s_{s.name}"] = round(s.rate, 2)
        out[f"cpu_steps_per_s_{s.name}"] = round(s.cpu_rate, 2)
    # Ratios on wall-clock rates (the headline) and on CPU-time rates (same code cost, but
    # insensitive to other processes competing for the cores during the run).
    for suffix, rate in (("", lambda s: s.rate), ("_cpu", lambda s: s.cpu_rate)):
        for scen in ("merging", "overtaking"):
            out[f"ratio_mpc_overhead_{scen}{suffix}"] = round(rate(by[f"{scen}_mpc"]) / rate(by[f"{scen}_highway"]), 3)
        out[f"ratio_mpc_overhead{suffix}"] = min(
            out[f"ratio_mpc_overhead_merging{suffix}"], out[f"ratio_mpc_overhead_overtaking{suffix}"]
        )
        out[f"ratio_vs_stock_merge{suffix}"] = round(rate(by["merging_mpc"]) / rate(by["stock_merge"]), 3)
        # Today's traffic stepping against main's before issue 15, same scenario, cell and MPC.
        out[f"ratio_vs_current_merging_high{suffix}"] = round(
            rate(by["merging_mpc"]) / rate(by["merging_mpc_legacy"]), 3
        )
    for solver, names in (("sqp", ("merging_mpc", "overtaking_mpc")), ("ipopt", ("merging_ipopt", "overtaking_ipopt"))):
        st = _merge_stats([by[n].env.controller.stats for n in names])
        for k, v in st.summary_ms().items():
            out[f"mpc_{solver}_{k}"] = round(v, 4) if k.endswith("ms") else v
        out[f"mpc_{solver}_solves"] = st.solves
        out[f"mpc_{solver}_fallbacks"] = st.fallbacks
    gap = cost_gap(
        recorder.params,
        by["merging_mpc"].env.controller.solver,
        MPCSolver(
            by["merging_ipopt"].env.controller.config.model_copy(
                update={"dt": by["merging_mpc"].env.controller.config.dt}
            )
        ),
    )
    out.update({k: round(v, 4) if isinstance(v, float) else v for k, v in gap.items()})
    out["default_solver"] = "sqp" if out["sqp_cost_gap_pct_max"] <= 1.0 else "ipopt"
    return out


def print_table(out: dict) -> None:
    from rich.table import Table

    from learningflow.cli.consoles import console

    table = Table(title=f"bench sim ({out['cell']}, {out['rounds']} x {out['steps_per_round']} steps interleaved)")
    table.add_column("metric")
    table.add_column("value", justify="right")
    for k, v in out.items():
        if k not in ("cell", "rounds", "steps_per_round"):
            table.add_row(k, f"{v:.3f}" if isinstance(v, float) else str(v))
    console().print(table)


def run(json_output: bool = False, rounds: int = 16, steps: int = 12) -> dict:
    """Measure, print the table and, with json_output, a last line of flat JSON."""
    out = measure(rounds=rounds, steps=steps)
    print_table(out)
    if json_output:
        print(json.dumps(out))
    return out


if __name__ == "__main__":
    run(json_output="--json" in sys.argv[1:])
