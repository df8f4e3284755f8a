"""States for the dry run: recorded by driving the scenario, plus terminal probes derived from them."""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Sequence

from learningflow.reward.errors import SandboxEnvironmentError
from learningflow.sim.reward_state import RewardState

DEFAULT_N_STATES = 200
DEFAULT_SEED = 0


@functools.lru_cache(maxsize=8)
def recorded_states(scenario: str, n: int = DEFAULT_N_STATES, seed: int = DEFAULT_SEED) -> tuple[RewardState, ...]:
    """States recorded by `sim.scenarios.record_states` (cached: the drive takes seconds)."""
    from learningflow.sim.scenarios import SCENARIOS, record_states

    if scenario not in SCENARIOS:
        raise ValueError(f"unknown scenario {scenario!r}; valid scenarios: {', '.join(SCENARIOS)}")
    try:
        states = record_states(scenario, n, seed)
    except Exception as exc:  # the simulator failing is not the reward code's fault
        raise SandboxEnvironmentError(
            f"recording states for scenario {scenario!r} failed: {type(exc).__name__}: {exc}"
        ) from exc
    if not states:
        raise SandboxEnvironmentError(f"scenario {scenario!r} recorded no states")
    return tuple(states)


LOITER_PROGRESS = 0.1  # m per step; at or below this the ego is not getting closer to the target


def _picks(states: Sequence[RewardState], k: int) -> list[RewardState]:
    base = [s for s in states if not (s.success or s.collided or s.timeout)] or list(states)
    return [base[round(i * (len(base) - 1) / max(1, k - 1))] for i in range(min(k, len(base)))]


def loiter_probes(states: Sequence[RewardState], k: int = 3) -> list[RewardState]:
    """Non-terminal states with the progress zeroed: what driving without approaching the target pays.

    The accumulation check compares this per-step pay over `max_steps` with the success reward.
    """
    return [dataclasses.replace(s, progress=0.0) for s in _picks(states, k)]


def terminal_probes(states: Sequence[RewardState], k: int = 3) -> list[RewardState]:
    """Success, collision and timeout variants of up to `k` non-terminal states.

    Random drives rarely reach the target, so without probes the success reward would go
    unchecked; each probe is a recorded state with only the outcome flags (and, for a timeout,
    the step) changed.
    """
    probes: list[RewardState] = []
    for s in _picks(states, k):
        last = max(0, s.max_steps - 1)
        probes.append(dataclasses.replace(s, success=True, collided=False, timeout=False))
        probes.append(dataclasses.replace(s, success=False, collided=True, timeout=False))
        probes.append(dataclasses.replace(s, success=False, collided=False, timeout=True, step=last))
    return probes
