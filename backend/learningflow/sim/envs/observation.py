"""The paper's observation matrix, built with numpy only (no pandas on the step path).

Row 0: ego relative to its destination (dx, dy, v, dpsi). Rows 1..N_obs: the nearest
surrounding vehicles relative to the ego (dx, dy, dv, dpsi), nearest first, zero padded.
Column 4 is the presence mask. Everything is scaled to O(1) and clipped to [-5, 5].
"""

from __future__ import annotations

import numpy as np
from gymnasium import spaces
from highway_env.envs.common.observation import ObservationType

N_FEATURES = 5  # dx, dy, v or dv, dpsi, present
LATERAL_SCALE = 10.0  # m, a few lane widths
CLIP = 5.0


def wrap(a: np.ndarray | float):
    """Angles in [-pi, pi)."""
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


class PaperObservation(ObservationType):
    """(N_obs + 1, 5) float32 matrix described in the module docstring."""

    def space(self) -> spaces.Box:
        return spaces.Box(-CLIP, CLIP, shape=(self.env.cfg.n_obs + 1, N_FEATURES), dtype=np.float32)

    def observe(self) -> np.ndarray:
        env, cfg = self.env, self.env.cfg
        ego = env.vehicle
        obs = np.zeros((cfg.n_obs + 1, N_FEATURES), dtype=np.float64)
        dest = env.destination  # (x, y, psi)
        obs[0] = (
            (dest[0] - ego.position[0]) / env.route_length,
            (dest[1] - ego.position[1]) / LATERAL_SCALE,
            ego.speed / cfg.speed_limit,
            wrap(dest[2] - ego.heading) / np.pi,
            1.0,
        )
        others = [v for v in env.road.vehicles if v is not ego]
        if others:
            pos = np.array([v.position for v in others])
            rel = pos - ego.position
            dist = np.hypot(rel[:, 0], rel[:, 1])
            near = np.argsort(dist, kind="stable")
            near = near[dist[near] <= cfg.perception_distance][: cfg.n_obs]
            if near.size:
                speed = np.array([others[i].speed for i in near])
                heading = np.array([others[i].heading for i in near])
                rows = obs[1 : 1 + near.size]
                rows[:, 0] = rel[near, 0] / cfg.perception_distance
                rows[:, 1] = rel[near, 1] / LATERAL_SCALE
                rows[:, 2] = (speed - ego.speed) / cfg.speed_limit
                rows[:, 3] = wrap(heading - ego.heading) / np.pi
                rows[:, 4] = 1.0
        return np.clip(obs, -CLIP, CLIP).astype(np.float32)
