"""Warm dry-run children: one process per untrusted program, the pool refilled at once, dead children dropped;
a hostile program that burns its process's CPU (killed by the limits) leaves the next check untouched."""

from __future__ import annotations

import sys
from pathlib import Path

from learningflow.reward import check_reward
from learningflow.reward.check import dry_run_pool
from learningflow.reward.pool import WarmPool
from learningflow.sim.reward_state import RewardState
from learningflow.sim.scenarios import default_reward_code

ECHO = [sys.executable, "-c", "import sys; print(sys.stdin.read().upper())"]
HOSTILE = Path(__file__).parent / "hostile"


def test_each_take_is_a_fresh_process_and_the_pool_refills():
    pool = WarmPool(ECHO, env=lambda: {}, cwd=".", size=2)
    pool.fill()
    first = pool.take()
    second = pool.take()
    assert first.pid != second.pid and len(pool._ready) == 2  # refilled as soon as one was taken
    assert first.communicate("one")[0].strip() == "ONE" and second.communicate("two")[0].strip() == "TWO"
    waiting = list(pool._ready)
    waiting[0].kill()
    waiting[0].wait()
    third = pool.take()  # the dead child is skipped, never handed out
    assert third.pid == waiting[1].pid and third.communicate("x")[0].strip() == "X"
    cold = WarmPool(ECHO, env=lambda: {}, cwd=".", size=0).take()  # no pool: a cold child per request
    assert cold.communicate("y")[0].strip() == "Y"


def test_a_program_that_burns_its_process_does_not_touch_the_next_check(states: list[RewardState]):
    burned = check_reward((HOSTILE / "cpu_burn.py").read_text(), "merging", states)
    assert not burned.ok and any(
        ("CPU-time limit" in e) or ("ms per call" in e) or ("wall-clock" in e) for e in burned.errors
    )
    after = check_reward(default_reward_code("merging"), "merging", states)
    assert after.ok, after.errors  # a new child, untouched by the first
    assert all(p.poll() is None for p in dry_run_pool()._ready)  # the warm ones wait, alive
