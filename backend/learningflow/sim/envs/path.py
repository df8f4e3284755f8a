"""A reference path made of consecutive highway-env lanes (e.g. ramp -> merge lane).

Gives the lane interface the MPC reference needs (`position(s, r)`, `heading_at(s)`,
`local_coordinates(xy)`) over the whole route, so waypoints may lie beyond the current lane.
"""

from __future__ import annotations

import bisect

import numpy as np
from highway_env.road.lane import AbstractLane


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
