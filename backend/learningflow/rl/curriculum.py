"""Epsilon-greedy curriculum (paper eq. 12): the approved cell w.p. 1-eps, a random cell w.p. eps."""

from __future__ import annotations

from collections.abc import Sequence

import gymnasium as gym
import numpy as np

from learningflow.rl.settings import EpsSchedule
from learningflow.sim.curriculum import DENSITIES, CurriculumCell, all_cells


def target_mix() -> list[CurriculumCell]:
    """The target task mix of the evaluation: every density, random motion mode."""
    return [CurriculumCell(density=d, motion="random") for d in DENSITIES]


class EpsGreedyCurriculum(gym.Wrapper):
    """Picks the cell of every episode on reset (no environment rebuild); the pick goes into info."""

    def __init__(
        self,
        env: gym.Env,
        cell: CurriculumCell,
        eps: float,
        seed: int,
        pool: Sequence[CurriculumCell] | None = None,
    ):
        super().__init__(env)
        if not 0.0 <= eps <= 1.0:
            raise ValueError(f"eps must be in [0, 1], got {eps}")
        self.cell = cell
        self.eps = eps
        self.rng = np.random.default_rng(seed)
        self.pool = list(pool) if pool else all_cells()
        self.eps_pick = False

    def reset(self, *, seed=None, options=None):
        self.eps_pick = bool(self.rng.random() < self.eps)
        cell = self.pool[int(self.rng.integers(len(self.pool)))] if self.eps_pick else self.cell
        obs, info = self.env.reset(seed=seed, options={**(options or {}), "cell": cell})
        info["eps_pick"] = self.eps_pick
        return obs, info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        info["eps_pick"] = self.eps_pick
        return obs, reward, terminated, truncated, info


def eps_at(stage_index: int, schedule: EpsSchedule | None = None) -> float:
    """eps of a stage under a schedule (default: 0.3 * 0.8**stage, floor 0.05)."""
    return (schedule or EpsSchedule()).at(stage_index)
