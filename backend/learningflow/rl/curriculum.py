"""Epsilon-greedy curriculum (paper eq. 12): the approved cell w.p. 1-eps, a random cell w.p. eps; a rehearsal
share of the other episodes may replay chosen cells (the target mix, cells mastered before) against forgetting."""

from __future__ import annotations

import math
from collections.abc import Sequence

import gymnasium as gym
import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from learningflow.rl.settings import EpsSchedule
from learningflow.sim.curriculum import DENSITIES, CurriculumCell, all_cells

MAX_REHEARSAL_SHARE = 0.5  # at least half of the non-eps episodes stay on the approved cell


def target_mix() -> list[CurriculumCell]:
    """The target task mix of the evaluation: every density, random motion mode."""
    return [CurriculumCell(density=d, motion="random") for d in DENSITIES]


class Rehearsal(BaseModel):
    """Cells replayed beside a stage's approved cell: each non-eps episode is one of `cells` with probability
    `share` (in proportion to `weights`, uniformly without them), else the approved cell. Empty: every non-eps
    episode plays the approved cell."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    cells: tuple[str, ...] = ()
    share: float = Field(0.0, ge=0.0, le=MAX_REHEARSAL_SHARE)
    weights: tuple[float, ...] = ()  # relative weight of each cell, in the order of `cells` (empty: uniform)

    @field_validator("cells")
    @classmethod
    def _known_cells(cls, cells: tuple[str, ...]) -> tuple[str, ...]:
        for key in cells:
            CurriculumCell.parse_key(key)  # the error lists every valid cell
        repeated = sorted({c for c in cells if cells.count(c) > 1})
        if repeated:
            raise ValueError(f"rehearsal cells must be distinct; repeated: {', '.join(repeated)}")
        return cells

    @field_validator("weights")
    @classmethod
    def _positive_weights(cls, weights: tuple[float, ...]) -> tuple[float, ...]:
        bad = [w for w in weights if not (math.isfinite(w) and w > 0)]
        if bad:
            raise ValueError(f"rehearsal weights must be positive numbers; got {', '.join(map(str, bad))}")
        return weights

    @model_validator(mode="after")
    def _share_needs_cells(self) -> Rehearsal:
        if self.share > 0 and not self.cells:
            raise ValueError("a rehearsal share needs at least one cell")
        if self.weights and len(self.weights) != len(self.cells):
            raise ValueError(
                f"rehearsal weights need one number per cell: {len(self.cells)} cells, {len(self.weights)} weights"
            )
        return self

    def probabilities(self) -> tuple[float, ...]:
        """Each cell's share of the rehearsed episodes, in the order of `cells`."""
        weights = self.weights or (1.0,) * len(self.cells)
        return tuple(w / sum(weights) for w in weights)

    def without(self, cell: str) -> Rehearsal:
        """The same rehearsal when `cell` is the approved one (a cell is never rehearsed beside itself)."""
        kept = [i for i, c in enumerate(self.cells) if c != cell]
        return Rehearsal(
            cells=tuple(self.cells[i] for i in kept),
            share=self.share if kept else 0.0,
            weights=tuple(self.weights[i] for i in kept) if self.weights else (),
        )


class EpsGreedyCurriculum(gym.Wrapper):
    """Picks the cell of every episode on reset (no environment rebuild); the pick goes into info."""

    def __init__(
        self,
        env: gym.Env,
        cell: CurriculumCell,
        eps: float,
        seed: int,
        pool: Sequence[CurriculumCell] | None = None,
        rehearsal: Rehearsal | None = None,
    ):
        super().__init__(env)
        if not 0.0 <= eps <= 1.0:
            raise ValueError(f"eps must be in [0, 1], got {eps}")
        self.cell = cell
        self.eps = eps
        self.rng = np.random.default_rng(seed)
        self.pool = list(pool) if pool else all_cells()
        self.rehearsal = rehearsal or Rehearsal()
        self.rehearsed = [CurriculumCell.parse_key(k) for k in self.rehearsal.cells]
        self.rehearsed_p = self.rehearsal.probabilities() if self.rehearsal.weights else None  # once, not per episode
        self.eps_pick = False

    def _pick(self) -> CurriculumCell:
        """The next episode's cell; without a rehearsal share the draws are exactly those of plain eq. 12, and
        without weights those of a uniform rehearsal."""
        self.eps_pick = bool(self.rng.random() < self.eps)
        if self.eps_pick:
            return self.pool[int(self.rng.integers(len(self.pool)))]
        if self.rehearsal.share > 0 and self.rng.random() < self.rehearsal.share:
            if self.rehearsed_p is not None:
                return self.rehearsed[int(self.rng.choice(len(self.rehearsed), p=self.rehearsed_p))]
            return self.rehearsed[int(self.rng.integers(len(self.rehearsed)))]
        return self.cell

    def reset(self, *, seed=None, options=None):
        obs, info = self.env.reset(seed=seed, options={**(options or {}), "cell": self._pick()})
        info["eps_pick"] = self.eps_pick
        return obs, info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        info["eps_pick"] = self.eps_pick
        return obs, reward, terminated, truncated, info


def eps_at(stage_index: int, schedule: EpsSchedule | None = None) -> float:
    """eps of a stage under a schedule (default: 0.3 * 0.8**stage, floor 0.05)."""
    return (schedule or EpsSchedule()).at(stage_index)
