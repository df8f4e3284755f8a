"""Epsilon-greedy curriculum (paper eq. 12): the approved cell w.p. 1-eps, a random cell w.p. eps."""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from learningflow.sim.curriculum import CurriculumCell, all_cells


class EpsGreedyCurriculum(gym.Wrapper):
    """Picks the cell of every episode on reset; no environment rebuild."""

    def __init__(self, env: gym.Env, cell: CurriculumCell, eps: float, seed: int):
        super().__init__(env)
        self.cell = cell
        self.eps = eps
        self.rng = np.random.default_rng(seed)
        self.cells = all_cells()
        self.eps_pick = False

    def reset(self, *, seed=None, options=None):
        self.eps_pick = bool(self.rng.random() < self.eps)
        cell = self.cells[int(self.rng.integers(len(self.cells)))] if self.eps_pick else self.cell
        obs, info = self.env.reset(seed=seed, options={**(options or {}), "cell": cell})
        info["eps_pick"] = self.eps_pick
        return obs, info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        info["eps_pick"] = self.eps_pick
        return obs, reward, terminated, truncated, info


def eps_at(stage_index: int, start: float = 0.3, decay: float = 0.8, floor: float = 0.05) -> float:
    """Exponential decay of eps over stages, never below `floor`."""
    return max(floor, start * decay**stage_index)
