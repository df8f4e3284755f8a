"""A run's final policy at a budget: the best of its last few checkpoints on validation seeds.

Consecutive checkpoints of one run can differ by 20 points at high density, so the last one may be a lucky or an
unlucky draw. With `Selection(last=k)` the policy of a budget b is, among the k latest checkpoints trained within b
episodes, the one with the highest success on the validation seeds (every density, motion random; ties: the later
checkpoint). The validation seeds are disjoint from the evaluation seeds and from every training seed, and the same
rule holds for every method of an experiment, so the comparison stays fair. `last=1` is the latest checkpoint.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from pydantic import BaseModel, ConfigDict, Field

from learningflow.rl.evaluation import CELL_SEED_STRIDE, EVAL_SEED_BASE
from learningflow.sim.curriculum import DENSITIES

VALIDATION_SEED_BASE = EVAL_SEED_BASE + 10 * CELL_SEED_STRIDE * len(DENSITIES)  # above every default evaluation seed


class Selection(BaseModel):
    """How a run's final policy is chosen; unknown keys fail."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    last: int = Field(1, ge=1, le=20, description="checkpoints considered before each budget (1: the latest)")
    episodes: int = Field(10, ge=1, le=1000, description="validation episodes per density")
    seed: int = Field(VALIDATION_SEED_BASE, ge=0, description="first validation seed (cell k: seed + 100000 k)")

    @property
    def active(self) -> bool:
        return self.last > 1


@dataclass(frozen=True)
class Candidate:
    """One stored checkpoint as the rule sees it: its stage, episodes trained, path and validation success."""

    stage_index: int
    episodes: int
    path: str
    validation: dict | None = None  # {seed, episodes, success, cells}; None: not validated

    def validated_by(self, selection: Selection) -> bool:
        v = self.validation
        return v is not None and v.get("seed") == selection.seed and v.get("episodes") == selection.episodes


def candidates(checkpoints: Sequence[Candidate], budget: int, selection: Selection) -> list[Candidate]:
    """The `selection.last` latest checkpoints trained within `budget` episodes, oldest first."""
    within = sorted((c for c in checkpoints if c.episodes <= budget), key=lambda c: c.stage_index)
    return within[-selection.last :]


def choose(pool: Sequence[Candidate], selection: Selection) -> tuple[Candidate, dict]:
    """The chosen checkpoint and a record of the choice (every candidate's validation success, the rule).

    Raises ValueError when the pool is empty or a candidate lacks its validation (validate them first)."""
    if not pool:
        raise ValueError("no checkpoint within the budget: the run has not trained that far")
    if not selection.active:
        return pool[-1], {}
    missing = [c.stage_index for c in pool if not c.validated_by(selection)]
    if missing:
        raise ValueError(f"checkpoints of stages {missing} are not validated on seed {selection.seed} yet")
    best = max(reversed(pool), key=lambda c: c.validation["success"])  # reversed: ties go to the later one
    record = {
        "rule": f"best validation success of the last {selection.last} checkpoints",
        "validation_seed": selection.seed,
        "validation_episodes": selection.episodes,
        "candidates": [{"stage_index": c.stage_index, "success": c.validation["success"]} for c in pool],
        "chosen_stage": best.stage_index,
    }
    return best, record


def validation_record(selection: Selection, cells: Sequence[dict]) -> dict:
    """A checkpoint's validation from its cell results (evaluate_cell dicts): success % over every density."""
    episodes = sum(c["episodes"] for c in cells)
    success = 100.0 * sum(c["success"] for c in cells) / episodes if episodes else 0.0
    return {
        "seed": selection.seed,
        "episodes": selection.episodes,
        "success": round(success, 2),
        "cells": {c["density"]: round(100.0 * c["success"] / c["episodes"], 2) for c in cells},
    }
