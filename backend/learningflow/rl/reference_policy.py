"""A reference policy for the evaluation matrix: one constant action of the paper's action space, whatever it sees.

A learned policy should beat every such open-loop driver; where one matches the learned policies, the cell is won
without reacting to traffic (docs/results.md, session 18, overtaking_hard).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from learningflow.sim.envs.action import LANE_CHANGES, N_WAYPOINTS, SPEED_FRACTIONS

JOB_PREFIX = "constant:"  # an evaluation job's checkpoint that names a constant action instead of a file
SIZES = (N_WAYPOINTS, len(SPEED_FRACTIONS), len(LANE_CHANGES))
MEANING = (
    f"waypoint 0-{N_WAYPOINTS - 1}, speed 0-{len(SPEED_FRACTIONS) - 1} "
    f"({', '.join(f'{100 * f:g}' for f in SPEED_FRACTIONS)} % of the limit), lane change 0-2 (left, keep, right)"
)


@dataclass(frozen=True)
class ConstantPolicy:
    """Plays `action` (waypoint, speed fraction, lane change indices) at every step, SB3's `predict` interface."""

    action: tuple[int, int, int]

    @classmethod
    def parse(cls, text: str) -> ConstantPolicy:
        """'3,2,0' -> ConstantPolicy((3, 2, 0)); anything else is a ValueError that says what the numbers mean."""
        words = [w.strip() for w in text.split(",")]
        if len(words) != 3 or not all(w.isdigit() for w in words):
            raise ValueError(f"a constant action is three integers like 3,2,0 ({MEANING}); got {text!r}")
        action = tuple(int(w) for w in words)
        if any(a >= n for a, n in zip(action, SIZES, strict=True)):
            raise ValueError(f"constant action {text!r} is out of range: {MEANING}")
        return cls(action)

    @classmethod
    def every(cls) -> list[ConstantPolicy]:
        """All constant actions of the action space (5 x 5 x 3 = 75), in index order."""
        return [cls(a) for a in itertools.product(*map(range, SIZES))]

    @classmethod
    def from_job(cls, checkpoint: str) -> ConstantPolicy | None:
        """The constant action an evaluation job's checkpoint names ('constant:3,2,0'), or None for a file."""
        return cls.parse(checkpoint.removeprefix(JOB_PREFIX)) if checkpoint.startswith(JOB_PREFIX) else None

    @property
    def job_name(self) -> str:
        """What an evaluation job carries as its checkpoint for this policy (jobs stay plain JSON)."""
        return JOB_PREFIX + self.text

    @property
    def text(self) -> str:
        """The action as `parse` reads it: '3,2,0'."""
        return ",".join(map(str, self.action))

    @property
    def label(self) -> str:
        return "constant " + self.text

    def predict(self, observation, deterministic: bool = True) -> tuple[np.ndarray, None]:
        return np.asarray(self.action, dtype=np.int64), None
