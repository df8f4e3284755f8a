"""One sub-step's snapshot of the road: positions, directions and lane coordinates, computed once.

Between two `Road.step` calls nothing moves, yet the stock IDM/MOBIL code recomputes each
vehicle's lane coordinates (`lane.local_coordinates`) and `direction` / `velocity` many times
per sub-step. A `Frame` computes them for every entity at once with numpy. Each vectorized
expression is the stock scalar expression applied row by row: `np.vecdot` is the same dot
kernel as `np.dot` on 2-vectors, and a ufunc gives the same bits on an array as on a scalar
(both checked in tests/sim/test_traffic_equivalence.py), so every value equals the stock one.
"""

from __future__ import annotations

import numpy as np
from highway_env.road.lane import AbstractLane, SineLane, StraightLane
from highway_env.vehicle.objects import Landmark


def positions(entities: list) -> np.ndarray:
    """(n, 2) array of the entities' positions (one concatenation: far cheaper than unpacking each)."""
    return np.concatenate([e.position for e in entities]).reshape(-1, 2)


class LaneCoords:
    """Every entity's (s, lateral) on one lane, and who is on it (stock `on_lane`, margin 1)."""

    __slots__ = ("s", "lat", "members")

    def __init__(self, s: list, lat: list, members: list) -> None:
        self.s, self.lat, self.members = s, lat, members

    @classmethod
    def scalar(cls, lane: AbstractLane, entities: list, pos: np.ndarray) -> LaneCoords:
        """Any lane type, through its own scalar code."""
        coords = [lane.local_coordinates(p) for p in pos]
        s, lat = [c[0] for c in coords], [c[1] for c in coords]
        members = [
            k
            for k, e in enumerate(entities)
            if not isinstance(e, Landmark) and lane.on_lane(e.position, s[k], lat[k], margin=1)
        ]
        return cls(s, lat, members)


class LaneTable:
    """The straight and sine lanes of a network as columns, for all lanes x entities at once."""

    def __init__(self, lanes: list[AbstractLane]) -> None:
        simple = [lane for lane in lanes if type(lane) in (StraightLane, SineLane)]
        self.complete = len(simple) == len(lanes)  # rows are then the lanes in the network's order
        self.row = {id(lane): i for i, lane in enumerate(simple)}
        self.start = np.array([lane.start for lane in simple], dtype=float).reshape(-1, 1, 2)
        self.direction = np.array([lane.direction for lane in simple], dtype=float).reshape(-1, 1, 2)
        self.lateral = np.array([lane.direction_lateral for lane in simple], dtype=float).reshape(-1, 1, 2)
        sines = [lane for lane in simple if type(lane) is SineLane]
        self.sine = np.array([self.row[id(lane)] for lane in sines], dtype=int)
        self.amplitude = np.array([lane.amplitude for lane in sines], dtype=float)[:, None]
        self.pulsation = np.array([lane.pulsation for lane in sines], dtype=float)[:, None]
        self.phase = np.array([lane.phase for lane in sines], dtype=float)[:, None]
        # on_lane(margin=1): |lat| <= width / 2 + 1 and -VEHICLE_LENGTH <= s < length + VEHICLE_LENGTH
        self.half = np.array([lane.width / 2 + 1 for lane in simple])[:, None]
        self.lo = np.array([-lane.VEHICLE_LENGTH for lane in simple])[:, None]
        self.hi = np.array([lane.length + lane.VEHICLE_LENGTH for lane in simple])[:, None]

    def coords(self, pos: np.ndarray, eligible: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Lanes x entities arrays: s, lateral, on-lane flags (stock local_coordinates / on_lane)."""
        delta = pos[None, :, :] - self.start
        s = np.vecdot(delta, self.direction)
        lat = np.vecdot(delta, self.lateral)
        if self.sine.size:  # SineLane.local_coordinates: lateral offset from the sine centre line
            k = self.sine
            lat[k] = lat[k] - self.amplitude * np.sin(self.pulsation * s[k] + self.phase)
        on = eligible & (np.abs(lat) <= self.half) & (self.lo <= s) & (s < self.hi)
        return s, lat, on


class Frame:
    """Snapshot of `road.vehicles + road.objects` until the next state update."""

    def __init__(self, road) -> None:
        self.entities = road.vehicles + road.objects
        self.index = {id(e): k for k, e in enumerate(self.entities)}
        self.pos = positions(self.entities) if self.entities else np.zeros((0, 2))
        self._lanes: dict[int, LaneCoords] = {}
        self.table: LaneTable | None = getattr(road.network, "lane_table", lambda: None)()
        self._arrays: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self._rows: tuple[list, list, list] | None = None
        self._closing: list | None = None

    def fresh_for(self, road) -> bool:
        """Still the same entities (a vehicle added or removed invalidates the snapshot)."""
        n = len(road.vehicles) + len(road.objects)
        return n == len(self.entities)

    def lane_arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Every table lane x every entity: s, lateral, on-lane flags (computed once per sub-step)."""
        if self._arrays is None:
            eligible = np.array([not isinstance(e, Landmark) for e in self.entities], dtype=bool)
            self._arrays = self.table.coords(self.pos, eligible)
        return self._arrays

    def coords(self, lane: AbstractLane) -> LaneCoords:
        found = self._lanes.get(id(lane))
        if found is None:
            row = self.table.row.get(id(lane)) if self.table is not None else None
            if row is None:
                found = LaneCoords.scalar(lane, self.entities, self.pos)
            else:
                if self._rows is None:  # first lane query of this sub-step: every lane at once
                    self._rows = tuple(a.tolist() for a in self.lane_arrays())
                s, lat, on = self._rows
                found = LaneCoords(s[row], lat[row], [k for k, ok in enumerate(on[row]) if ok])
            self._lanes[id(lane)] = found
        return found

    def s_of(self, lane: AbstractLane, entity) -> float:
        """Stock `lane.local_coordinates(entity.position)[0]`."""
        k = self.index.get(id(entity))
        return self.coords(lane).s[k] if k is not None else lane.local_coordinates(entity.position)[0]

    def sr_of(self, lane: AbstractLane, entity) -> tuple[float, float]:
        """Stock `lane.local_coordinates(entity.position)`."""
        k = self.index.get(id(entity))
        if k is None:
            return lane.local_coordinates(entity.position)
        coords = self.coords(lane)
        return coords.s[k], coords.lat[k]

    def closing(self, i: int, j: int) -> float:
        """Stock `np.dot(e_i.velocity - e_j.velocity, e_i.direction)`: i's closing speed on j."""
        if self._closing is None:
            heading = np.array([float(e.heading) for e in self.entities])
            speed = np.array([float(e.speed) for e in self.entities])
            direction = np.stack([np.cos(heading), np.sin(heading)], axis=1)  # stock `direction`
            velocity = speed[:, None] * direction  # stock `velocity` = speed * direction
            self._closing = np.vecdot(velocity[:, None, :] - velocity[None, :, :], direction[:, None, :]).tolist()
        return self._closing[i][j]
