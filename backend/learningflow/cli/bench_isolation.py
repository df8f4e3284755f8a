"""Added cost of the operating-system layer (reward/isolation.py) per env step, for `bench sandbox`.

The layer costs the kernel a little on every system call (the seccomp filter runs) and on every path
opened (Landlock's check), and adds four system calls per reward call (the CPU timers of `CpuLimited`).
So the figure is built from measured terms: `os_isolation_overhead_us` = system calls per env step
(counted with strace over COUNT_STEPS steps of merging with a reward program, minus the start-up
alone) x the added ns per system call (getppid timed in one process before and after `isolate()`,
best of 5 batches), plus paths opened per step x the added ns per open(), plus the timers'
calls at the isolated cost (four: two timers on, two off). An end-to-end A/B figure is printed
beside it: two env processes with identical work take turns, ROUNDS turns, then one isolates and
the other (the control) does not, ROUNDS more; (A after - A before) - (B after - B before) on
medians. On a shared 2-core VM that one is noise of +-100 us around a 3.5 ms step, far above the
5 us target: read it as a check that nothing larger is hidden.
"""

from __future__ import annotations

import multiprocessing
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

ROUNDS = 20
STEPS = 40
SYSCALLS = 20_000
OPENS = 2_000
COUNT_STEPS = 200
MODULE = "learningflow.cli.bench_isolation"
TIMER_CALLS = 4  # system calls CpuLimited adds per reward call (one reward call per env step)
CELL = "low/normal"


def _syscall_ns() -> float:
    """ns per cheap system call (getppid), best of 5 batches."""
    best = float("inf")
    for _ in range(5):
        t0 = time.thread_time_ns()
        for _ in range(SYSCALLS):
            os.getppid()
        best = min(best, (time.thread_time_ns() - t0) / SYSCALLS)
    return best


def _open_ns() -> float:
    """ns per open() + close() of a file for reading (what Landlock checks), best of 5 batches."""
    best = float("inf")
    for _ in range(5):
        t0 = time.thread_time_ns()
        for _ in range(OPENS):
            os.close(os.open(__file__, os.O_RDONLY))
        best = min(best, (time.thread_time_ns() - t0) / OPENS)
    return best


def count_syscalls(steps: int) -> tuple[float, float] | None:
    """(system calls, openat calls) per env step, from `strace -c`; None without strace."""
    strace = shutil.which("strace")
    if strace is None:
        return None
    totals = []
    for n in (0, steps):
        with tempfile.NamedTemporaryFile("r", suffix=".txt") as out:
            subprocess.run(
                [strace, "-f", "-c", "-o", out.name, sys.executable, "-m", MODULE, "--steps", str(n)],
                check=True,
                capture_output=True,
            )
            rows = [line.split() for line in out.read().splitlines()]
        total = next(int(r[3]) for r in rows if r and r[-1] == "total")
        opens = sum(int(r[3]) for r in rows if r and r[-1] in ("openat", "open", "openat2"))
        totals.append((total, opens))
    return (totals[1][0] - totals[0][0]) / steps, (totals[1][1] - totals[0][1]) / steps


def _steps_only(n: int) -> None:
    """Build the env as the worker does and run n steps (what `count_syscalls` traces)."""
    import numpy as np

    from learningflow.reward import compile_reward
    from learningflow.sim.scenarios import default_reward_code, make_env

    env = make_env("merging", cell=CELL, reward_fn=compile_reward(default_reward_code("merging")))
    env.reset(seed=0)
    for i, action in enumerate(np.random.default_rng(0).integers([5, 5, 3], size=(n, 3))):
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset(seed=i)


def _worker(conn, isolated: bool) -> None:
    """Build the env, restrict itself if asked, then answer each seed with CPU us per step."""
    import numpy as np

    from learningflow.reward import compile_reward
    from learningflow.reward.isolation import isolate
    from learningflow.sim.scenarios import default_reward_code, make_env

    env = make_env("merging", cell=CELL, reward_fn=compile_reward(default_reward_code("merging")))
    actions = np.random.default_rng(0).integers([5, 5, 3], size=(STEPS, 3))

    def run(seed: int) -> float:
        env.reset(seed=seed)
        t0 = time.thread_time_ns()
        for i, action in enumerate(actions):
            _, _, terminated, truncated, _ = env.step(action)
            if terminated or truncated:
                env.reset(seed=seed + i + 1)
        return 1e-3 * (time.thread_time_ns() - t0) / STEPS

    run(0)  # warm-up: first reset, MPC solver, lazy imports
    conn.send("ready")
    while (seed := conn.recv()) is not None:
        if seed == "isolate":
            conn.send(isolate(memory_mb=1024).summary if isolated else "none")
        elif seed == "syscall":
            conn.send((_syscall_ns(), _open_ns()))
        else:
            conn.send(run(seed))
    env.close()


def measure() -> dict:
    ctx = multiprocessing.get_context("forkserver")
    workers = []
    for isolated in (True, False):  # A, then the control B
        parent, child = ctx.Pipe()
        proc = ctx.Process(target=_worker, args=(child, isolated), daemon=True)
        proc.start()
        workers.append((parent, proc))
    for conn, _ in workers:
        conn.recv()

    def phase() -> tuple[list[list[float]], list[float]]:
        steps: list[list[float]] = [[], []]
        for r in range(ROUNDS):
            for k, (conn, _) in enumerate(workers):  # the same seeds for both, in turns
                conn.send(1000 + r)
                steps[k].append(conn.recv())
        conn = workers[0][0]
        conn.send("syscall")
        return steps, conn.recv()  # (ns per getppid, ns per open) in A

    try:
        before, syscall_before = phase()
        layers = []
        for conn, _ in workers:
            conn.send("isolate")
            layers.append(conn.recv())
        after, syscall_after = phase()
    finally:
        for conn, proc in workers:
            conn.send(None)
            proc.join(timeout=30)
    med = statistics.median
    change = [med(after[k]) - med(before[k]) for k in (0, 1)]
    syscall_ns = syscall_after[0] - syscall_before[0]
    open_ns = syscall_after[1] - syscall_before[1]
    counted = count_syscalls(COUNT_STEPS)
    out = {
        "os_isolation_syscall_ns_before": round(syscall_before[0], 1),
        "os_isolation_syscall_ns_after": round(syscall_after[0], 1),
        "os_isolation_open_ns_before": round(syscall_before[1], 1),
        "os_isolation_open_ns_after": round(syscall_after[1], 1),
        "os_isolation_end_to_end_us": round(change[0] - change[1], 1),
        "os_isolation_step_us": round(med(before[0]), 1),
        "os_isolation_layers": layers[0],
    }
    if counted is not None:
        calls, opens = counted
        out["os_isolation_syscalls_per_step"] = round(calls, 1)
        out["os_isolation_opens_per_step"] = round(opens, 2)
        timer = TIMER_CALLS * syscall_after[0]  # setitimer on and off around each reward call
        out["os_isolation_overhead_us"] = round((calls * syscall_ns + opens * open_ns + timer) / 1000, 3)
    else:  # no strace: only the end-to-end figure, noisy
        out["os_isolation_overhead_us"] = out["os_isolation_end_to_end_us"]
    return out


if __name__ == "__main__":
    if "--steps" in sys.argv:
        _steps_only(int(sys.argv[sys.argv.index("--steps") + 1]))
    else:
        print(measure())
