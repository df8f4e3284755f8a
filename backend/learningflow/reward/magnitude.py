"""Magnitude checks over dry-run results: warnings for the reviewer, never a rejection on their own.

The headline check is the paper's failure case: per-step shaping that, accumulated over an
episode of `max_steps`, can out-pay the terminal success reward, so loitering beats finishing.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from learningflow.sim.reward_state import RewardState

Result = tuple[float, dict[str, float]]

LARGE_STEP = 100.0  # |component| per step beyond which PPO value targets get unwieldy
DOMINANT_SHARE = 0.9  # share of per-step magnitude that makes one component drown the rest
LOITER_PROGRESS = 0.1  # m per step: not getting closer to the target
SLOW_CALL_US = 200.0  # mean microseconds per call worth telling the reviewer about


@dataclass(frozen=True)
class Magnitudes:
    """Per-component (min, mean, max) over all evaluated states, and the reviewer's warnings."""

    component_ranges: dict[str, tuple[float, float, float]]
    warnings: list[str]


def _terminal(s: RewardState) -> bool:
    return s.success or s.collided or s.timeout


def component_ranges(results: Sequence[Result]) -> dict[str, tuple[float, float, float]]:
    values: dict[str, list[float]] = {}
    for _, components in results:
        for name, v in components.items():
            values.setdefault(name, []).append(v)
    return {n: (min(vs), sum(vs) / len(vs), max(vs)) for n, vs in values.items()}


def analyse(states: Sequence[RewardState], results: Sequence[Result]) -> Magnitudes:
    """Warnings about scale and incentives; `states[i]` produced `results[i]`."""
    warnings: list[str] = []
    steps = [(s, r) for s, r in zip(states, results, strict=True) if not _terminal(s)]
    success = [r[0] for s, r in zip(states, results, strict=True) if s.success]
    collision = [r[0] for s, r in zip(states, results, strict=True) if s.collided]
    timeout = [r[0] for s, r in zip(states, results, strict=True) if s.timeout]
    max_steps = max((s.max_steps for s in states), default=0)

    # Steps that get no closer to the target: their pay is what loitering earns.
    loiter = [r for s, r in steps if s.progress <= LOITER_PROGRESS]
    if loiter and success:
        r_success = min(success)
        best_step = max(r[0] for r in loiter)
        if best_step > 0 and max_steps * best_step > r_success:
            warnings.append(
                f"accumulated per-step reward can exceed the success reward: without getting "
                f"closer to the target a step pays up to {best_step:.3g}, x max_steps={max_steps} "
                f"= {max_steps * best_step:.3g} > success reward {r_success:.3g}; the policy may "
                "learn to drive around instead of finishing (the paper's failure case). Scale "
                "the per-step terms down, tie them to progress, or raise the success bonus."
            )
            for name in sorted({n for r in loiter for n in r[1]}):
                top = max(r[1].get(name, 0.0) for r in loiter)
                if top > 0 and max_steps * top > r_success:
                    warnings.append(
                        f"component {name!r} alone pays up to {top:.3g} per step without "
                        f"progress; over max_steps={max_steps} that is {max_steps * top:.3g}, "
                        f"more than the success reward {r_success:.3g}"
                    )
    if steps and success:
        per_step = [r[0] for _, r in steps]
        mean_step = sum(per_step) / len(per_step)
        if collision and mean_step < 0 and max_steps * mean_step < max(collision):
            warnings.append(
                f"per-step penalties average {mean_step:.3g}; over max_steps={max_steps} they "
                f"cost {max_steps * mean_step:.3g}, worse than a collision ({max(collision):.3g}): "
                "crashing early can pay better than driving on. Make the collision penalty larger "
                "or the per-step penalties smaller."
            )
    elif not success:
        warnings.append("no success state was evaluated; the success reward could not be checked")
    if success and timeout and max(timeout) >= min(success):
        warnings.append(
            f"a timeout ({max(timeout):.3g}) pays at least as much as a success "
            f"({min(success):.3g}); reward reaching the target more than running out of time"
        )

    ranges = component_ranges(results)
    for name, (lo, _, hi) in ranges.items():
        if max(abs(lo), abs(hi)) > LARGE_STEP:
            warnings.append(
                f"component {name!r} reaches {hi if abs(hi) >= abs(lo) else lo:.3g}; values beyond "
                f"+-{LARGE_STEP:g} make PPO's value targets large, consider rescaling"
            )
    step_ranges = component_ranges([r for _, r in steps])
    for name, (lo, _, hi) in step_ranges.items():
        if lo == hi and lo != 0.0:
            warnings.append(
                f"component {name!r} is the constant {lo:.3g} on every non-terminal step: it only "
                "changes the incentive to end episodes early or late, not how to drive"
            )
    magnitude = {n: sum(abs(r[1].get(n, 0.0)) for _, r in steps) for n in step_ranges}
    total = sum(magnitude.values())
    if len(magnitude) > 1 and total > 0:
        name, share = max(((n, m / total) for n, m in magnitude.items()), key=lambda x: x[1])
        if share > DOMINANT_SHARE:
            warnings.append(
                f"component {name!r} makes up {100 * share:.0f}% of the per-step reward magnitude; "
                "the other terms will hardly influence learning"
            )
    return Magnitudes(component_ranges=ranges, warnings=warnings)
