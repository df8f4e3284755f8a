"""The hostile corpus: every program is rejected with an actionable reason, and we survive it."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from learningflow.reward import (
    DryRunLimits,
    RewardCodeError,
    RewardRuntimeError,
    check_reward,
    compile_reward,
)
from learningflow.sim.reward_state import RewardState

HOSTILE = sorted((Path(__file__).parent / "hostile").glob("*.py"))
LIMITS = DryRunLimits(cpu_seconds=1.0, memory_mb=256, wall_seconds=15.0)


def _header(path: Path, key: str) -> str | None:
    for line in path.read_text().splitlines()[:3]:
        if line.startswith(f"# {key}:"):
            return line.split(":", 1)[1].strip()
    return None


def test_the_corpus_is_big_enough() -> None:
    assert len(HOSTILE) >= 40
    assert all(_header(p, "expect") for p in HOSTILE), "every program names its expected reason"


@pytest.mark.parametrize("path", HOSTILE, ids=[p.stem for p in HOSTILE])
def test_check_reward_rejects_with_reason(path: Path, states: list[RewardState]) -> None:
    report = check_reward(path.read_text(), "merging", states, limits=LIMITS)
    assert not report.ok
    assert report.errors
    reasons = "\n".join(report.errors)
    assert re.search(_header(path, "expect") or "", reasons), reasons
    # a person can act on it: the reason is a sentence, not a bare exception name
    assert len(reasons) > 25


@pytest.mark.parametrize("path", HOSTILE, ids=[p.stem for p in HOSTILE])
def test_in_process_call_fails_safely(path: Path, states: list[RewardState]) -> None:
    """What the trainer does (compile, call every step) never escapes or takes the process down."""
    if _header(path, "inprocess"):
        pytest.skip(_header(path, "inprocess"))
    with pytest.raises((RewardCodeError, RewardRuntimeError)):
        program = compile_reward(path.read_text())
        for s in states:
            program(s)


def test_a_good_reward_still_works_after_the_corpus(states: list[RewardState]) -> None:
    code = "def reward(state):\n    x = 0.1 * state.speed\n    return x, {'speed': x}\n"
    report = check_reward(code, "merging", states, limits=LIMITS)
    assert report.ok, report.errors
    assert compile_reward(code)(states[0])[0] == pytest.approx(0.1 * states[0].speed)
