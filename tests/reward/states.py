"""Synthetic reward states for sandbox tests: every RewardState field, varied, including terminals."""

from __future__ import annotations

import dataclasses
import math
import random

from learningflow.sim.reward_state import RewardState

BASE = RewardState(
    speed=20.0, speed_limit=30.0, heading_error=0.05, distance_to_goal=150.0, progress=1.2,
    lane_index=1, on_target_lane=False, lane_changed=False, front_gap=35.0, rear_gap=math.inf,
    time_headway=1.75, nearest_distance=12.0, n_vehicles=4, step=0, max_steps=30,
    collided=False, success=False, timeout=False, density="low", motion="normal",
)  # fmt: skip


def synthetic_states(n: int = 60, seed: int = 0, max_steps: int = 30) -> list[RewardState]:
    """Episodes of `max_steps` steps; each episode ends in success, collision or timeout."""
    rng = random.Random(seed)
    out: list[RewardState] = []
    step = 0
    for i in range(n):
        last = step == max_steps - 1 or rng.random() < 0.05
        outcome = rng.choice(("success", "collided", "timeout")) if last else None
        speed = rng.uniform(0.0, 30.0)
        gap = rng.choice((math.inf, rng.uniform(2.0, 80.0)))
        out.append(
            dataclasses.replace(
                BASE,
                speed=speed,
                heading_error=rng.uniform(-0.3, 0.3),
                distance_to_goal=max(0.0, 300.0 - 10.0 * step),
                progress=rng.uniform(-0.5, 3.0),
                lane_index=rng.randrange(3),
                on_target_lane=rng.random() < 0.5,
                lane_changed=rng.random() < 0.1,
                front_gap=gap,
                time_headway=gap / speed if speed > 0 and gap != math.inf else math.inf,
                nearest_distance=rng.uniform(1.0, 60.0),
                n_vehicles=rng.randrange(9),
                step=step,
                max_steps=max_steps,
                collided=outcome == "collided",
                success=outcome == "success",
                timeout=outcome == "timeout",
                density=rng.choice(("empty", "low", "medium", "high")),
                motion=rng.choice(("defensive", "normal", "aggressive")),
            )
        )
        step = 0 if last else step + 1
        _ = i
    return out
