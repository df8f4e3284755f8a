"""`learningflow bench sandbox`: added cost per call of a sandboxed reward vs the same plain function.

The sandboxed call is what the trainer does every environment step: `program(state)` with the
guards compiled in and the result checked. The plain call runs the same source with real
`math`/`numpy` and no checks. Each is timed in thread CPU time over recorded states, in many
short interleaved samples; the overhead is min(sandboxed) - min(plain) per call (the minimum is
the least noisy estimate on a shared machine), the median difference is reported alongside.
"""

from __future__ import annotations

import builtins
import json
import math
import statistics
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from rich.table import Table

from learningflow.cli import bench_isolation, bench_review, consoles
from learningflow.reward import check_reward, compile_reward
from learningflow.reward.program import compile_reward as _compile  # for cache_clear
from learningflow.reward.states import recorded_states
from learningflow.sim.reward_state import RewardState
from learningflow.sim.scenarios import default_reward_code

SCENARIO = "merging"
N_STATES = 200
REPEATS = 200  # many short samples: the minimum then misses the other load on the machine
PASSES = 2  # passes over the states per timing sample
TARGET_US = 5.0

NUMPY_REWARD = '''
def reward(state):
    """Typical generated style: numpy clipping, smooth terms, terminal outcomes."""
    speed = 0.1 * np.clip(state.speed / state.speed_limit, 0.0, 1.0)
    heading = -0.05 * np.tanh(abs(state.heading_error))
    headway = -0.1 * max(0.0, 1.0 - state.time_headway / 2.0)
    progress = 0.02 * state.progress
    terminal = 10.0 if state.success else (-10.0 if state.collided else 0.0)
    components = {"speed": speed, "heading": heading, "headway": headway,
                  "progress": progress, "terminal": terminal}
    return sum(components.values()), components
'''

LOOP_REWARD = '''
def reward(state):
    """Weights table and a loop over the components."""
    weights = {"speed": 0.1, "progress": 0.02, "lane": -0.05, "gap": -0.1}
    raw = {
        "speed": min(state.speed / state.speed_limit, 1.0),
        "progress": state.progress,
        "lane": 1.0 if state.lane_changed else 0.0,
        "gap": 1.0 if state.front_gap < 10.0 else 0.0,
    }
    components = {}
    total = 0.0
    for name, value in raw.items():
        components[name] = weights[name] * value
        total += components[name]
    return total, components
'''


def _plain(code: str) -> Callable[[RewardState], Any]:
    namespace: dict[str, Any] = {"math": math, "np": np, "__builtins__": builtins}
    exec(compile(code, "<plain>", "exec"), namespace)
    return namespace["reward"]


def _per_call_us(fn: Callable[[RewardState], Any], states: Sequence[RewardState]) -> float:
    """CPU time of this thread per call (not wall time: time spent preempted is not counted)."""
    t0 = time.thread_time_ns()
    for _ in range(PASSES):
        for s in states:
            fn(s)
    return 1e-3 * (time.thread_time_ns() - t0) / (PASSES * len(states))


def measure(code: str, states: Sequence[RewardState]) -> dict[str, float]:
    """Sandboxed and plain per-call times (min and median over interleaved repeats)."""
    sandboxed, plain = compile_reward(code), _plain(code)
    _per_call_us(sandboxed, states[:10]), _per_call_us(plain, states[:10])  # warm up
    s_times, p_times = [], []
    for _ in range(REPEATS):
        s_times.append(_per_call_us(sandboxed, states))
        p_times.append(_per_call_us(plain, states))
    return {
        "sandboxed_us": min(s_times),
        "plain_us": min(p_times),
        "overhead_us": min(s_times) - min(p_times),
        "overhead_median_us": statistics.median(s_times) - statistics.median(p_times),
    }


def _compile_costs(code: str) -> dict[str, float]:
    _compile.cache_clear()
    t0 = time.perf_counter()
    compile_reward(code)
    cold_ms = 1e3 * (time.perf_counter() - t0)
    n = 20_000
    t0 = time.perf_counter()
    for _ in range(n):
        compile_reward(code)
    return {"compile_cold_ms": cold_ms, "compile_cached_us": 1e6 * (time.perf_counter() - t0) / n}


def run(json_output: bool) -> dict:
    """Measure, print a table, and (with json_output) end with one flat JSON line."""
    states = list(recorded_states(SCENARIO, N_STATES, 0))
    programs = {
        "manual": default_reward_code(SCENARIO),
        "numpy": NUMPY_REWARD,
        "loop": LOOP_REWARD,
    }
    results = {name: measure(code, states) for name, code in programs.items()}
    costs = _compile_costs(programs["manual"])
    t0 = time.perf_counter()
    report = check_reward(programs["manual"], SCENARIO, states)
    dry_run_s = time.perf_counter() - t0

    flat: dict[str, Any] = {
        "benchmark": "sandbox",
        "scenario": SCENARIO,
        "states": len(states),
        "sandbox_overhead_us": round(results["manual"]["overhead_us"], 3),
        "sandbox_overhead_max_us": round(max(r["overhead_us"] for r in results.values()), 3),
        "target_us": TARGET_US,
        "within_target": max(r["overhead_us"] for r in results.values()) < TARGET_US,
        "compile_cold_ms": round(costs["compile_cold_ms"], 3),
        "compile_cached_us": round(costs["compile_cached_us"], 3),
        "check_reward_s": round(dry_run_s, 3),
        "check_reward_ok": report.ok,
        **bench_review.measure(),  # the reviewer's wait over HTTP: edit check and approval, warm and cold
        **bench_isolation.measure(),  # the OS layer's added cost per env step (reward/isolation.py)
    }
    for name, r in results.items():
        for key, value in r.items():
            flat[f"{name}_{key}"] = round(value, 3)

    table = Table(title=f"sandboxed reward call vs plain Python ({len(states)} {SCENARIO} states)")
    for column in ("program", "plain us", "sandboxed us", "overhead us (min)", "overhead us (median)"):
        table.add_column(column, justify="left" if column == "program" else "right")
    for name, r in results.items():
        table.add_row(
            name,
            f"{r['plain_us']:.2f}",
            f"{r['sandboxed_us']:.2f}",
            f"{r['overhead_us']:.2f}",
            f"{r['overhead_median_us']:.2f}",
        )
    console = consoles.console(highlight=False)
    console.print(table)
    console.print(
        f"target < {TARGET_US:g} us added per call: "
        f"{'met' if flat['within_target'] else 'NOT met'}; compile_reward cold "
        f"{flat['compile_cold_ms']:.2f} ms, cached {flat['compile_cached_us']:.2f} us; "
        f"check_reward (dry-run subprocess) {flat['check_reward_s']:.2f} s"
    )
    console.print(
        f"over HTTP: edit check p50 {flat['edit_check_ms_p50']:.0f} ms warm, {flat['edit_check_cold_ms_p50']:.0f} ms "
        f"cold ({flat['warm_speedup']:.2f}x); approve an edit p50 {flat['approve_edit_ms_p50']:.0f} ms"
    )
    console.print(
        f"OS isolation ({flat['os_isolation_layers']}): {flat['os_isolation_overhead_us']:.3f} us per env step "
        f"(target < {TARGET_US:g}) = {flat.get('os_isolation_syscalls_per_step', '?')} system calls x "
        f"({flat['os_isolation_syscall_ns_after']:.1f} - {flat['os_isolation_syscall_ns_before']:.1f}) ns; "
        f"end to end {flat['os_isolation_end_to_end_us']:.0f} us (noise) "
        f"on a {flat['os_isolation_step_us']:.0f} us step"
    )
    if json_output:
        print(json.dumps(flat))
    return flat
