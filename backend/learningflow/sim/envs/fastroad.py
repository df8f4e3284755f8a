"""Faster highway-env `Road`/`RoadNetwork` with results identical to the stock classes.

highway-env spends its time in `get_closest_lane_index` (every vehicle, every sub-step, every
lane), `neighbour_vehicles` (several calls per IDM vehicle per sub-step, each over all
vehicles) and the pairwise collision checks. Each override here first prunes with a vectorized
numpy bound (with a safety margin far above its rounding error), then runs the stock scalar code
on the survivors in the stock order, so every decision, tie-break included, is the same.
tests/sim/test_fastroad.py compares whole trajectories against the stock classes.
"""

from __future__ import annotations

import math

import numpy as np
from highway_env.road.lane import AbstractLane, SineLane, StraightLane
from highway_env.road.road import Road, RoadNetwork
from highway_env.vehicle.objects import Landmark

MARGIN = 1e-6  # m (or rad): pruning slack, >> float rounding of the vectorized bounds


class FastRoadNetwork(RoadNetwork):
    """`get_closest_lane_index` that evaluates only the lanes that can be the closest one."""

    @classmethod
    def from_network(cls, net: RoadNetwork) -> FastRoadNetwork:
        fast = cls()
        fast.graph = net.graph
        return fast

    def add_lane(self, _from: str, _to: str, lane: AbstractLane) -> None:
        super().add_lane(_from, _to, lane)
        self._table = None  # lanes changed: rebuild the lookup table

    def _lane_table(self) -> tuple[list, list, list]:
        """Lanes in the stock iteration order, and per lane the numbers of a distance bound.

        Straight and sine lanes share a straight base line; for a sine lane the lateral offset
        differs from the base one by at most its amplitude, which gives a lower bound. Plain
        Python floats: for ten-odd lanes they are several times faster than numpy.
        """
        table = getattr(self, "_table", None)
        if table is None:
            lanes = [
                ((a, b, i), lane) for a, tos in self.graph.items() for b, ls in tos.items() for i, lane in enumerate(ls)
            ]
            bounds, other = [], []
            for k, (_, lane) in enumerate(lanes):
                if type(lane) in (StraightLane, SineLane):
                    sine = type(lane) is SineLane
                    bounds.append(
                        (
                            k,
                            *map(
                                float,
                                (*lane.start, *lane.direction, *lane.direction_lateral, lane.length, lane.heading),
                            ),
                            float(lane.amplitude) if sine else 0.0,
                            not sine,
                        )
                    )
                else:
                    other.append(k)
            self._table = table = (lanes, bounds, other)
        return table

    def get_closest_lane_index(self, position: np.ndarray, heading: float | None = None):
        lanes, bounds, other = self._lane_table()
        px, py = float(position[0]), float(position[1])
        lower: list[tuple[float, int]] = []
        exact: dict[int, float] = {}
        best = math.inf  # a distance some lane achieves exactly
        for k in other:  # other lane types: their own (exact) distance
            exact[k] = float(lanes[k][1].distance_with_heading(position, heading))
            lower.append((exact[k], k))
            best = min(best, exact[k])
        for k, sx, sy, d0, d1, l0, l1, length, lane_heading, amp, is_exact in bounds:
            dx, dy = px - sx, py - sy
            s, r = dx * d0 + dy * d1, dx * l0 + dy * l1
            # distance = |r| + max(s - length, 0) + max(-s, 0) + |wrapped heading error|;
            # for a sine lane |r| >= |r_base| - amplitude and its heading term is >= 0.
            dist = max(abs(r) - amp, 0.0) + max(s - length, 0.0) + max(-s, 0.0)
            if is_exact:
                if heading is not None:
                    dist += abs((heading - lane_heading + math.pi) % (2 * math.pi) - math.pi)
                best = min(best, dist)
            lower.append((dist, k))
        # Only lanes whose lower bound reaches the best distance can be the stock argmin;
        # evaluate those exactly, in the stock order (np.argmin keeps the first minimum).
        candidates = sorted(k for bound, k in lower if bound <= best + MARGIN)
        distances = [
            exact[k] if k in exact else lanes[k][1].distance_with_heading(position, heading) for k in candidates
        ]
        return lanes[candidates[int(np.argmin(distances))]][0]


class FastRoad(Road):
    """`neighbour_vehicles` and collision checks pruned by vectorized bounds (same results)."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        if not isinstance(self.network, FastRoadNetwork) and self.network is not None:
            self.network = FastRoadNetwork.from_network(self.network)
        self._snapshot = None

    # Positions change only in step(); act() and step() bracket the cached snapshot.
    def act(self) -> None:
        self._snapshot = None
        super().act()

    def step(self, dt: float) -> None:
        for vehicle in self.vehicles:
            vehicle.step(dt)
        self._snapshot = None
        vehicles, objects = self.vehicles, self.objects
        n = len(vehicles)
        if n == 0:
            return
        pos = np.array([v.position for v in vehicles])
        half_diag = np.array([v.diagonal for v in vehicles]) / 2
        reach = np.array([v.speed for v in vehicles]) * dt
        dist = np.hypot(pos[:, None, 0] - pos[None, :, 0], pos[:, None, 1] - pos[None, :, 1])
        # Stock early exit: |p_j - p_i| > (diag_i + diag_j) / 2 + speed_i dt -> no effect.
        close = dist <= half_diag[:, None] + half_diag[None, :] + reach[:, None] + MARGIN
        if objects:
            opos = np.array([o.position for o in objects])
            odiag = np.array([o.diagonal for o in objects]) / 2
            odist = np.hypot(pos[:, None, 0] - opos[None, :, 0], pos[:, None, 1] - opos[None, :, 1])
            oclose = odist <= half_diag[:, None] + odiag[None, :] + reach[:, None] + MARGIN
        for i in range(n):
            vehicle = vehicles[i]
            for j in np.flatnonzero(close[i, i + 1 :]) + i + 1:  # stock order over j > i
                vehicle.handle_collisions(vehicles[j], dt)
            if objects:
                for j in np.flatnonzero(oclose[i]):
                    vehicle.handle_collisions(objects[j], dt)

    def _others(self):
        """All vehicles and objects with their positions, cached until the next act/step."""
        everyone = self.vehicles + self.objects
        snap = self._snapshot
        if snap is None or len(snap[0]) != len(everyone):
            pos = np.array([v.position for v in everyone]).reshape(-1, 2)
            snap = self._snapshot = (everyone, pos, {})
        return snap

    def _lane_candidates(self, lane_index, lane: AbstractLane) -> np.ndarray:
        """Indices of the vehicles/objects that may satisfy lane.on_lane(margin=1)."""
        everyone, pos, cache = self._others()
        found = cache.get(lane_index)
        if found is None:
            if type(lane) is StraightLane:
                d = pos - lane.start
                s = d[:, 0] * lane.direction[0] + d[:, 1] * lane.direction[1]
                r = d[:, 0] * lane.direction_lateral[0] + d[:, 1] * lane.direction_lateral[1]
                ok = (
                    (np.abs(r) <= lane.width / 2 + 1 + MARGIN)
                    & (s >= -lane.VEHICLE_LENGTH - MARGIN)
                    & (s < lane.length + lane.VEHICLE_LENGTH + MARGIN)
                )
                found = np.flatnonzero(ok)
            else:
                found = np.arange(len(everyone))
            cache[lane_index] = found
        return found

    def neighbour_vehicles(self, vehicle, lane_index=None):
        if self.neighbour_vehicles_connected_lanes:
            return super().neighbour_vehicles(vehicle, lane_index)
        lane_index = lane_index or vehicle.lane_index
        if not lane_index:
            return None, None
        lane = self.network.get_lane(lane_index)
        s = lane.local_coordinates(vehicle.position)[0]
        s_front = s_rear = None
        v_front = v_rear = None
        everyone = self._others()[0]
        for k in self._lane_candidates(lane_index, lane):  # stock loop on the survivors
            v = everyone[k]
            if v is vehicle or isinstance(v, Landmark):
                continue
            s_v, lat_v = lane.local_coordinates(v.position)
            if not lane.on_lane(v.position, s_v, lat_v, margin=1):
                continue
            if s <= s_v and (s_front is None or s_v <= s_front):
                s_front = s_v
                v_front = v
            if s_v < s and (s_rear is None or s_v > s_rear):
                s_rear = s_v
                v_rear = v
        return v_front, v_rear
