"""Turn a decision (target lane, waypoint distance, reference speed) into an MPC reference.

The reference follows a highway-env lane (anything with `position(s, r)` and `heading_at(s)`):
a speed profile that moves from the current speed towards the reference speed at a comfortable
rate, arc lengths integrated from it, and a lateral offset that blends smoothly from the
current offset to the lane centre, reached at the chosen waypoint.
"""

from __future__ import annotations

from functools import lru_cache
from typing import Protocol

import numpy as np


class LaneLike(Protocol):
    def position(self, longitudinal: float, lateral: float) -> np.ndarray: ...

    def heading_at(self, longitudinal: float) -> float: ...


def wrap_angle(a: float) -> float:
    """Angle in [-pi, pi)."""
    return (a + np.pi) % (2 * np.pi) - np.pi


def lane_reference(
    lane: LaneLike,
    *,
    s0: float,
    r0: float,
    speed: float,
    heading: float,
    v_ref: float,
    waypoint_s: float,
    horizon: int,
    dt: float,
    comfort_acc: float = 2.0,
    min_blend: float = 8.0,
) -> np.ndarray:
    """(horizon, 4) rows [x, y, psi, v] along `lane`, starting from local coords (s0, r0).

    `waypoint_s` is the lane coordinate of the chosen waypoint, fixed for the whole policy
    period, so the lateral offset converges at it instead of chasing a receding target.
    """
    # Speed moves towards v_ref by at most comfort_acc * dt per step (no jump in position).
    v0, step = max(float(speed), 0.0), comfort_acc * dt
    k = _step_numbers(horizon)
    v = np.minimum(v0 + step * k, v_ref) if v_ref >= v0 else np.maximum(v0 - step * k, v_ref)
    s = float(s0) + np.cumsum(v) * dt
    # m, lateral blend length: up to the waypoint, never shorter than min_blend (no kink).
    dist = max(float(waypoint_s) - float(s0), min_blend)
    pi_t = np.pi * np.minimum((s - s0) / dist, 1.0)
    # Cosine blend r(t) = r0 (1 + cos(pi t)) / 2: r(0) = r0, r(1) = 0 with zero slope at both.
    r = r0 * 0.5 * (1.0 + np.cos(pi_t))
    slope = -r0 * 0.5 * np.pi * np.sin(pi_t) / dist  # dr/ds, zero once t = 1
    if hasattr(lane, "positions_headings"):
        xy, psi = lane.positions_headings(s, r)
    else:
        xy = np.array([lane.position(a, b) for a, b in zip(s, r, strict=True)])
        psi = np.array([lane.heading_at(a) for a in s])
    out = np.empty((horizon, 4))
    out[:, :2] = xy
    # Heading of the blended path, unwrapped near ego's heading.
    out[:, 2] = heading + (psi + np.arctan(slope) - heading + np.pi) % (2 * np.pi) - np.pi
    out[:, 3] = v
    return out


@lru_cache(maxsize=8)
def _step_numbers(horizon: int) -> np.ndarray:
    """1..horizon, built once per horizon (this runs on every MPC solve)."""
    k = np.arange(1, horizon + 1)
    k.setflags(write=False)
    return k
