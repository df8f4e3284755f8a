"""Action-space wrappers for learners that cannot take MultiDiscrete: DQN (flat) and SAC (relaxed).

Both work on `Discrete(n)` (treated as one sub-action) and `MultiDiscrete(nvec)` alike.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces


def sub_action_sizes(space: gym.Space) -> np.ndarray:
    """Sizes of the sub-actions of a (Multi)Discrete space."""
    if isinstance(space, spaces.Discrete):
        return np.array([int(space.n)])
    if isinstance(space, spaces.MultiDiscrete):
        return np.asarray(space.nvec, dtype=np.int64).ravel()
    raise TypeError(f"expected a Discrete or MultiDiscrete action space, got {space}")


def _native(space: gym.Space, sub: np.ndarray):
    return int(sub[0]) if isinstance(space, spaces.Discrete) else sub.astype(np.int64)


class FlatDiscreteActions(gym.ActionWrapper):
    """MultiDiscrete([5, 5, 3]) as Discrete(75) (mixed radix, last sub-action fastest), for DQN."""

    def __init__(self, env: gym.Env):
        super().__init__(env)
        self.nvec = sub_action_sizes(env.action_space)
        self.action_space = spaces.Discrete(int(np.prod(self.nvec)))

    def action(self, action) -> np.ndarray | int:
        sub = np.array(np.unravel_index(int(action), tuple(self.nvec)), dtype=np.int64)
        return _native(self.env.action_space, sub)


class RelaxedActions(gym.ActionWrapper):
    """A Box in [-1, 1] per sub-action, decoded by equal-width bins to each sub-action, for SAC."""

    def __init__(self, env: gym.Env):
        super().__init__(env)
        self.nvec = sub_action_sizes(env.action_space)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(len(self.nvec),), dtype=np.float32)

    def action(self, action) -> np.ndarray | int:
        unit = (np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0) + 1.0) / 2.0
        sub = np.minimum((unit * self.nvec).astype(np.int64), self.nvec - 1)
        return _native(self.env.action_space, sub)


ACTION_WRAPPERS: dict[str, type[gym.ActionWrapper] | None] = {
    "ppo": None,
    "a2c": None,
    "dqn": FlatDiscreteActions,
    "sac": RelaxedActions,
}
