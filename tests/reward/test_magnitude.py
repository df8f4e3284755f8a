"""Magnitude warnings, on hand-made states and results (no subprocess)."""

from __future__ import annotations

import dataclasses

from learningflow.reward.magnitude import analyse, component_ranges
from learningflow.sim.reward_state import RewardState

from tests.reward.states import BASE

STEP = dataclasses.replace(BASE, progress=0.0, max_steps=30)
MOVING = dataclasses.replace(BASE, progress=2.0, max_steps=30)
SUCCESS = dataclasses.replace(BASE, success=True, max_steps=30)
COLLISION = dataclasses.replace(BASE, collided=True, max_steps=30)
TIMEOUT = dataclasses.replace(BASE, timeout=True, max_steps=30)


def _r(**components: float) -> tuple[float, dict[str, float]]:
    return sum(components.values()), dict(components)


def _warnings(pairs: list[tuple[RewardState, tuple[float, dict[str, float]]]]) -> list[str]:
    return analyse([s for s, _ in pairs], [r for _, r in pairs]).warnings


def test_ranges_are_min_mean_max() -> None:
    assert component_ranges([_r(a=1.0), _r(a=3.0), _r(a=2.0)]) == {"a": (1.0, 2.0, 3.0)}


def test_balanced_reward_has_no_warnings() -> None:
    pairs = [
        (STEP, _r(progress=0.0, speed=0.05, success=0.0)),
        (MOVING, _r(progress=0.2, speed=0.04, success=0.0)),
        (SUCCESS, _r(progress=0.2, speed=0.05, success=10.0)),
        (COLLISION, _r(progress=0.0, speed=0.05, success=-10.0)),
    ]
    assert _warnings(pairs) == []


def test_loitering_shaping_beating_success_is_the_papers_failure_case() -> None:
    pairs = [
        (STEP, _r(speed=1.0, success=0.0)),
        (MOVING, _r(speed=1.0, success=0.0)),
        (SUCCESS, _r(speed=1.0, success=10.0)),
    ]
    warnings = _warnings(pairs)
    assert any("paper's failure case" in w and "30 = 30" in w for w in warnings)
    assert any("component 'speed' alone" in w for w in warnings)


def test_progress_shaping_is_not_counted_as_loitering() -> None:
    pairs = [(STEP, _r(progress=0.0, success=0.0)), (MOVING, _r(progress=2.0, success=0.0))]
    pairs.append((SUCCESS, _r(progress=2.0, success=10.0)))
    assert not any("failure case" in w for w in _warnings(pairs))


def test_per_step_penalties_worse_than_a_crash() -> None:
    pairs = [
        (STEP, _r(time=-1.0, outcome=0.0)),
        (MOVING, _r(time=-1.0, outcome=0.0)),
        (SUCCESS, _r(time=-1.0, outcome=10.0)),
        (COLLISION, _r(time=-1.0, outcome=-5.0)),
    ]
    assert any("crashing early" in w for w in _warnings(pairs))


def test_timeout_paying_like_success() -> None:
    pairs = [(STEP, _r(a=0.0)), (SUCCESS, _r(a=1.0)), (TIMEOUT, _r(a=1.0))]
    assert any("timeout" in w and "as much as a success" in w for w in _warnings(pairs))


def test_large_constant_and_dominant_components() -> None:
    pairs = [
        (STEP, _r(big=500.0, alive=0.1, tiny=0.0)),
        (MOVING, _r(big=400.0, alive=0.1, tiny=0.001)),
        (SUCCESS, _r(big=0.0, alive=0.1, tiny=1000.0)),
    ]
    warnings = _warnings(pairs)
    assert any("'big' reaches 500" in w for w in warnings)
    assert any("'alive' is the constant 0.1" in w for w in warnings)
    assert any("'big' makes up" in w for w in warnings)


def test_missing_success_state_is_said() -> None:
    assert any("no success state" in w for w in _warnings([(STEP, _r(a=0.0))]))
