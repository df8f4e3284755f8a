"""A reference path made of consecutive highway-env lanes (e.g. ramp -> merge lane).

Gives the lane interface the MPC reference needs (`position(s, r)`, `heading_at(s)`,
`local_coordinates(xy)`) over the whole route, so waypoints may lie beyond the current lane.
"""

from __future__ import annotations

import bisect

import numpy as np
from highway_env.road.lane import AbstractLane, SineLane, StraightLane


class LanePath:
    """Lanes joined end to end; s = 0 at the start of the first one."""

    def __init__(self, lanes: list[AbstractLane], lane_indices: list[tuple]) -> None:
        self.lanes = lanes
        self.lane_indices = lane_indices  # network index of each lane, same order
        self.starts = np.concatenate([[0.0], np.cumsum([lane.length for lane in lanes])])
        self.length = float(self.starts[-1])
        self.width = float(lanes[0].width_at(0))

    def _segment(self, s: float) -> int:
        """Lane holding arc length s (the first/last lane extends before/after the path)."""
        return min(max(bisect.bisect_right(self.starts, s) - 1, 0), len(self.lanes) - 1)

    def position(self, s: float, r: float) -> np.ndarray:
        k = self._segment(s)
        return self.lanes[k].position(s - self.starts[k], r)

    def heading_at(self, s: float) -> float:
        k = self._segment(s)
        return self.lanes[k].heading_at(s - self.starts[k])

    def positions_headings(self, s: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Vectorized `position` and `heading_at` for arrays of (s, r): (N, 2) and (N,)."""
        if len(self.lanes) == 1 or not len(s):
            return self._on_lane(0, s, r)
        seg = np.clip(np.searchsorted(self.starts, s, side="right") - 1, 0, len(self.lanes) - 1)
        if seg[0] == seg[-1] and (seg == seg[0]).all():  # the usual case: the whole horizon on one lane
            return self._on_lane(int(seg[0]), s, r)
        xy, psi = np.empty((len(s), 2)), np.empty(len(s))
        for k in np.unique(seg):
            m = seg == k
            xy[m], psi[m] = self._on_lane(int(k), s[m], r[m])
        return xy, psi

    def _on_lane(self, k: int, s: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Positions and headings of path coordinates (s, r) that lie on lane k."""
        lane, ls, lr = self.lanes[k], s - self.starts[k], r
        if type(lane) is SineLane:  # lateral wave added to a straight lane (highway-env)
            phase = lane.pulsation * ls + lane.phase
            lr = lr + lane.amplitude * np.sin(phase)
            psi = lane.heading + np.arctan(lane.amplitude * lane.pulsation * np.cos(phase))
        elif type(lane) is StraightLane:
            psi = np.full(len(ls), float(lane.heading))
        else:  # any other lane type: its own scalar methods
            xy = np.array([lane.position(a, b) for a, b in zip(ls, lr, strict=True)], dtype=float).reshape(-1, 2)
            return xy, np.array([lane.heading_at(a) for a in ls], dtype=float)
        return lane.start + ls[:, None] * lane.direction + lr[:, None] * lane.direction_lateral, psi

    def lane_index_at(self, s: float) -> tuple:
        return self.lane_indices[self._segment(s)]

    def local_coordinates(self, xy: np.ndarray) -> tuple[float, float]:
        """(s, r) on the lane whose own coordinates place xy inside it, else the nearest one."""
        best, best_cost = (0.0, 0.0), np.inf
        for k, lane in enumerate(self.lanes):
            s, r = lane.local_coordinates(xy)
            # Outside the lane's own [0, length] the distance to its ends counts as error.
            over = max(0.0, -s, s - lane.length)
            cost = abs(r) + over
            if cost < best_cost:
                best, best_cost = (float(s + self.starts[k]), float(r)), cost
        return best
