"""Faster highway-env `Road`/`RoadNetwork` with results identical to the stock classes.

highway-env spends its time in per-vehicle Python: the bicycle-model step and
`get_closest_lane_index` (every vehicle, every sub-step, every lane), `neighbour_vehicles`
(several calls per IDM vehicle per sub-step, each over all vehicles), IDM/MOBIL and the pairwise
collision checks. `FastRoad.act` lets all IDM vehicles decide in one compiled batch (`idm_batch`);
`FastRoad.step` integrates every vehicle at once, finds all closest lanes in one compiled bound
pass and prunes collision pairs (`step_kernel`); numpy computes every transcendental function that
feeds a state, so the arithmetic is the stock one (the pruning bounds may use numba's). Every
bound carries a safety margin far above its rounding error and the stock scalar code decides
whenever more than one candidate survives, so every decision, tie-break included, is the same.
Vehicles the batches cannot express act and step through their own methods, with a shared
`Frame`. tests/sim/test_traffic_equivalence.py compares whole trajectories against the stock classes.
"""

from __future__ import annotations

import math

import numpy as np
from highway_env.road.lane import AbstractLane, SineLane, StraightLane
from highway_env.road.road import Road, RoadNetwork
from highway_env.vehicle.behavior import IDMVehicle
from highway_env.vehicle.kinematics import Vehicle

from learningflow.sim.envs import step_kernel as K
from learningflow.sim.envs.frame import Frame, LaneTable, positions
from learningflow.sim.envs.idm_batch import IDMBatch, batchable
from learningflow.sim.envs.step_kernel import MARGIN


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
                            abs(float(lane.amplitude)) if sine else 0.0,  # |r| >= |r_base| - |A|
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

    def indexed_lanes(self) -> list:
        """(lane index, lane) of every lane in the stock iteration order (the same list until lanes change)."""
        return self._lane_table()[0]

    def _bound_matrix(self) -> np.ndarray:
        """The distance-bound numbers of `_lane_table` as `K.closest_lanes`' lane rows."""
        _, bounds, _ = self._lane_table()
        cols = getattr(self, "_bounds_of", None)
        if cols is None or cols[0] is not bounds:
            rows = [
                (sx * d0 + sy * d1, sx * l0 + sy * l1, d0, d1, l0, l1, length, heading, amp, exact)
                for _, sx, sy, d0, d1, l0, l1, length, heading, amp, exact in bounds
            ]
            self._bounds_of = cols = (bounds, np.array(rows, dtype=float).reshape(-1, 10))
        return cols[1]

    def lane_table(self) -> LaneTable:
        """Lane columns for the frames' batched lane coordinates (rebuilt when lanes change)."""
        lanes, _, _ = self._lane_table()
        table = getattr(self, "_frame_table", None)
        if table is None or getattr(self, "_frame_table_of", None) is not lanes:
            table = self._frame_table = LaneTable([lane for _, lane in lanes])
            self._frame_table_of = lanes
        return table

    def batch_lookup(self) -> bool:
        """Every lane has distance bounds (straight or sine), so `closest_rows` applies."""
        _, bounds, other = self._lane_table()
        return bool(bounds) and not other

    def closest_rows(self, state: np.ndarray) -> list:
        """Per row of `state` (columns PX, PY, PSI of step_kernel) the row in `indexed_lanes()` of the stock
        `get_closest_lane_index`: the compiled bound pass, and the scalar stock evaluation where it cannot decide."""
        rows = np.empty(len(state), dtype=np.int64)
        K.closest_lanes(state, self._bound_matrix(), rows)
        out = rows.tolist()
        if -1 in out:  # several lanes within the margin: the stock distances decide, stock order
            index = {ix: k for k, (ix, _) in enumerate(self._lane_table()[0])}
            out = [
                k if k >= 0 else index[self.get_closest_lane_index(state[i, :2], state[i, K.PSI])]
                for i, k in enumerate(out)
            ]
        return out


_ACT_BATCHABLE: dict[type, bool] = {}


def _batchable_act(vehicle) -> bool:
    """Its class acts through the stock IDM/MOBIL bodies `IDMBatch` reproduces (cached per class)."""
    cls = type(vehicle)
    found = _ACT_BATCHABLE.get(cls)
    if found is None:
        found = _ACT_BATCHABLE[cls] = batchable(vehicle)
    return found


BATCH_STEPS = (Vehicle.step, IDMVehicle.step)  # step() bodies FastRoad.step reproduces in bulk


def _batchable(vehicle) -> bool:
    """Its step(), action clipping and lane update are the stock ones, which `_step_batch` reproduces."""
    cls = type(vehicle)
    return (
        cls.step in BATCH_STEPS
        and cls.clip_actions is Vehicle.clip_actions
        and cls.on_state_update is Vehicle.on_state_update
    )


class FastRoad(Road):
    """Batched vehicle stepping, one shared `Frame` per sub-step, pruned collision pairs."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        if not isinstance(self.network, FastRoadNetwork) and self.network is not None:
            self.network = FastRoadNetwork.from_network(self.network)
        self._frame: Frame | None = None

    @property
    def frame(self) -> Frame:
        """This sub-step's snapshot; positions change only in step(), which drops it."""
        frame = self._frame
        if frame is None or not frame.fresh_for(self):
            frame = self._frame = Frame(self)
        return frame

    def act(self) -> None:
        """Stock order; each run of consecutive batchable IDM vehicles decides in one `IDMBatch.act`."""
        self._frame = None  # anything may have moved since the last sub-step (resets, tests)
        batch = IDMBatch.for_road(self)
        run: list = []
        for v in self.vehicles:
            if batch is not None and _batchable_act(v):
                run.append(v)
                continue
            self._act_run(batch, run)
            v.act()
        self._act_run(batch, run)

    @staticmethod
    def _act_run(batch, run: list) -> None:
        """Let `run` decide together (one by one if the batch cannot), then empty it."""
        if run and not batch.act(run):
            for v in run:
                v.act()
        run.clear()

    def step(self, dt: float) -> None:
        self._frame = None
        vehicles = self.vehicles
        if not vehicles:
            return
        batch = []
        for v in vehicles:
            if not self.record_history and _batchable(v):
                batch.append(v)
            else:
                v.step(dt)  # its own dynamics, its own step (vehicles step independently of each other)
        if batch:
            self._step_batch(batch, dt)
        self._collide(dt)

    def _step_batch(self, batch: list, dt: float) -> None:
        """`Vehicle.step` (and IDM's timer) of every vehicle in `batch`: step_kernel plus numpy's trigonometry."""
        state = np.empty((len(batch), 10))
        state[:, : K.PSI] = positions(batch)
        state[:, K.PSI :] = [
            (v.heading, v.speed, v.action["steering"], v.action["acceleration"], v.MAX_SPEED, v.MIN_SPEED,
             v.LENGTH / 2, v.crashed)
            for v in batch
        ]  # fmt: skip
        K.clip_actions(state)
        # slip angle beta = atan(tan(delta) / 2) at the centre of gravity, the course psi + beta
        beta = np.arctan(1 / 2 * np.tan(state[:, K.STEER]))
        course = state[:, K.PSI] + beta
        K.integrate(state, np.cos(course), np.sin(course), np.sin(beta), dt)
        for i, v in enumerate(batch):
            if v.impact is not None:  # a collision's push-out of the last sub-step, before the lane lookup
                state[i, : K.PSI] += v.impact
                v.crashed = True
                v.impact = None
        network = self.network
        rows = network.closest_rows(state) if network.batch_lookup() else None
        lanes = network.indexed_lanes() if rows is not None else None
        for i, (x, y, psi, speed, steer, acc) in enumerate(state[:, : K.MAX_SPEED].tolist()):
            v = batch[i]
            v.action["steering"], v.action["acceleration"] = steer, acc  # clip_actions writes them back
            if type(v).step is IDMVehicle.step:
                v.timer += dt
            position = v.position
            position[0], position[1] = x, y
            v.heading, v.speed = psi, speed
            if rows is None:
                v.on_state_update()
            else:  # on_state_update(): the closest lane
                v.lane_index, v.lane = lanes[rows[i]]

    def _collide(self, dt: float) -> None:
        """Stock pairwise `handle_collisions` (stock order), on the pairs `K.collision_pairs` keeps."""
        vehicles, objects = self.vehicles, self.objects
        everyone = vehicles + objects
        table = np.empty((len(everyone), 7))
        table[:, :2] = positions(everyone)
        table[:, 2:] = [(e.heading, e.speed, e.LENGTH, e.WIDTH, e.diagonal) for e in everyone]
        pairs = np.empty((len(vehicles) * len(everyone), 2), dtype=np.int64)
        count = K.collision_pairs(table, len(vehicles), dt, pairs)
        for i, j in pairs[:count].tolist():
            vehicles[i].handle_collisions(everyone[j], dt)

    def neighbour_vehicles(self, vehicle, lane_index=None):
        """Stock loop over the entities on the lane (from the frame), same tie-breaks."""
        if self.neighbour_vehicles_connected_lanes:
            return super().neighbour_vehicles(vehicle, lane_index)
        lane_index = lane_index or vehicle.lane_index
        if not lane_index:
            return None, None
        frame = self.frame
        lane = self.network.get_lane(lane_index)
        coords = frame.coords(lane)
        me = frame.index.get(id(vehicle))
        s = coords.s[me] if me is not None else lane.local_coordinates(vehicle.position)[0]
        s_front = s_rear = None
        k_front = k_rear = None
        s_all = coords.s
        for k in coords.members:
            if k == me:
                continue
            s_v = s_all[k]
            if s <= s_v and (s_front is None or s_v <= s_front):
                s_front, k_front = s_v, k
            if s_v < s and (s_rear is None or s_v > s_rear):
                s_rear, k_rear = s_v, k
        entities = frame.entities
        return (
            entities[k_front] if k_front is not None else None,
            entities[k_rear] if k_rear is not None else None,
        )
