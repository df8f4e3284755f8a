"""Faster highway-env `Road`/`RoadNetwork` with results identical to the stock classes.

highway-env spends its time in per-vehicle Python: the bicycle-model step and
`get_closest_lane_index` (every vehicle, every sub-step, every lane), `neighbour_vehicles`
(several calls per IDM vehicle per sub-step, each over all vehicles) and the pairwise collision
checks. `FastRoad.step` integrates every vehicle at once with numpy (the stock expressions, row
by row), finds all closest lanes in one vectorized bound pass, and prunes collision pairs; its
`act` shares one `Frame` (lane coordinates, directions) among all vehicles of a sub-step. Every
bound carries a safety margin far above its rounding error and the stock scalar code decides
whenever more than one candidate survives, so every decision, tie-break included, is the same.
tests/sim/test_traffic_equivalence.py compares whole trajectories against the stock classes.
"""

from __future__ import annotations

import math

import numpy as np
from highway_env.road.lane import AbstractLane, SineLane, StraightLane
from highway_env.road.road import Road, RoadNetwork
from highway_env.vehicle.behavior import IDMVehicle
from highway_env.vehicle.kinematics import Vehicle

from learningflow.sim.envs.frame import Frame, LaneTable
from learningflow.sim.envs.idm_batch import IDMBatch, batchable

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

    def indexed_lanes(self) -> list:
        """(lane index, lane) of every lane in the stock iteration order (the same list until lanes change)."""
        return self._lane_table()[0]

    def _bound_columns(self) -> tuple:
        """The distance-bound numbers of `_lane_table` as matrices for `closest_lane_indices`."""
        _, bounds, _ = self._lane_table()
        cols = getattr(self, "_bounds_of", None)
        if cols is None or cols[0] is not bounds:
            sx, sy, d0, d1, l0, l1, length, lane_heading, amp, is_exact = np.array(
                [b[1:] for b in bounds], dtype=float
            ).T
            project = np.array([np.concatenate([d0, l0]), np.concatenate([d1, l1])])  # (2, 2 lanes)
            offset = np.concatenate([sx * d0 + sy * d1, sx * l0 + sy * l1])
            not_exact = np.where(is_exact > 0, 0.0, math.inf)
            self._bounds_of = cols = (bounds, project, offset, length, lane_heading, amp, is_exact, not_exact)
        return cols[1:]

    def lane_table(self) -> LaneTable:
        """Lane columns for the frames' batched lane coordinates (rebuilt when lanes change)."""
        lanes, _, _ = self._lane_table()
        table = getattr(self, "_frame_table", None)
        if table is None or getattr(self, "_frame_table_of", None) is not lanes:
            table = self._frame_table = LaneTable([lane for _, lane in lanes])
            self._frame_table_of = lanes
        return table

    def closest_lane_indices(self, pos: np.ndarray, heading: np.ndarray) -> list:
        """`get_closest_lane_index` of every row of `pos` (m, 2) with `heading` (m,), batched.

        The distance bounds of the scalar version for all vehicles x lanes in one numpy pass;
        a vehicle with a single surviving lane gets it directly, others go through the scalar
        stock evaluation of their survivors.
        """
        lanes, bounds, other = self._lane_table()
        if other or not bounds:
            return [self.get_closest_lane_index(p, h) for p, h in zip(pos, heading, strict=True)]
        project, offset, length, lane_heading, amp, exact, not_exact = self._bound_columns()
        # (s, r) of every vehicle on every lane's base line in one product: s = p . d - start . d,
        # r = p . n - start . n (a different rounding from the scalar bounds, far below MARGIN).
        sr = pos @ project - offset
        s, r = sr[:, : len(bounds)], sr[:, len(bounds) :]
        # max(s - length, 0) + max(-s, 0) is max(s - length, -s, 0) for length >= 0.
        dist = np.maximum(np.abs(r) - amp, 0.0) + np.maximum(np.maximum(s - length, -s), 0.0)
        angle = np.abs((heading[:, None] - lane_heading + math.pi) % (2 * math.pi) - math.pi)
        dist += angle * exact
        best = (dist + not_exact).min(axis=1)  # not_exact: +inf on sine lanes (bounds, not exact)
        candidates = dist <= best[:, None] + MARGIN
        counts, first = candidates.sum(axis=1).tolist(), candidates.argmax(axis=1).tolist()
        out = []
        for i, (count, k) in enumerate(zip(counts, first, strict=True)):
            if count == 1:
                out.append(lanes[k][0])
            else:  # several lanes within the margin: the stock distances decide, stock order
                ks = np.flatnonzero(candidates[i]).tolist()
                d = [lanes[k][1].distance_with_heading(pos[i], heading[i]) for k in ks]
                out.append(lanes[ks[int(np.argmin(d))]][0])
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
    """Its step() and lane update are the stock ones, which `_step_batch` reproduces."""
    cls = type(vehicle)
    return cls.step in BATCH_STEPS and cls.on_state_update is Vehicle.on_state_update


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
        """`Vehicle.step` (and IDM's timer) of every vehicle in `batch`, as numpy rows."""
        for v in batch:
            if type(v).step is IDMVehicle.step:
                v.timer += dt
            v.clip_actions()
        steering = np.array([v.action["steering"] for v in batch])
        acceleration = np.array([v.action["acceleration"] for v in batch])
        speed = np.array([v.speed for v in batch], dtype=float)
        heading = np.array([v.heading for v in batch], dtype=float)
        half_length = np.array([v.LENGTH / 2 for v in batch], dtype=float)
        pos = np.array([v.position for v in batch], dtype=float)
        # Kinematic bicycle model, the stock expressions with the same operation order:
        # slip angle beta = atan(tan(delta) / 2) at the centre of gravity,
        beta = np.arctan(1 / 2 * np.tan(steering))
        # position += v (cos(psi + beta), sin(psi + beta)) dt,
        course = heading + beta
        pos += speed[:, None] * np.stack([np.cos(course), np.sin(course)], axis=1) * dt
        # heading rate v sin(beta) / (l / 2), speed rate = the acceleration command.
        new_heading = (heading + speed * np.sin(beta) / half_length * dt).tolist()
        new_speed = (speed + acceleration * dt).tolist()
        for i, v in enumerate(batch):
            if v.impact is not None:  # a collision's push-out of the last sub-step
                pos[i] += v.impact
                v.crashed = True
                v.impact = None
            v.position[:] = pos[i]
            v.heading, v.speed = new_heading[i], new_speed[i]
        # on_state_update(): every vehicle's closest lane, one batched lookup.
        for v, lane_index in zip(batch, self.network.closest_lane_indices(pos, np.array(new_heading)), strict=True):
            v.lane_index = lane_index
            v.lane = self.network.get_lane(lane_index)

    def _collide(self, dt: float) -> None:
        """Stock pairwise `handle_collisions`, skipping the pairs it would leave untouched.

        A pair is skipped when the stock sphere test rejects it, or when the lateral axis of
        the first one's rectangle separates the two rectangles, swept by one sub-step's motion
        too: then the stock separating-axis test finds neither an intersection nor a coming
        one and changes nothing. Both tests keep a margin far above their rounding error.
        """
        vehicles, objects = self.vehicles, self.objects
        everyone = vehicles + objects
        n = len(vehicles)
        pos = np.array([v.position for v in everyone])
        heading = np.array([float(v.heading) for v in everyone])
        speed = np.array([float(v.speed) for v in everyone])
        half_diag = np.array([v.diagonal for v in everyone]) / 2
        reach = half_diag[:n] + speed[:n] * dt + MARGIN
        # Stock early exit: |p_j - p_i| > (diag_i + diag_j) / 2 + speed_i dt -> no effect.
        dist = np.hypot(pos[:n, None, 0] - pos[None, :, 0], pos[:n, None, 1] - pos[None, :, 1])
        ii, jj = np.nonzero(dist <= reach[:, None] + half_diag)
        keep = jj > ii  # vehicles: each pair once (j > i); objects: every one (their index >= n)
        ii, jj = ii[keep], jj[keep]
        if ii.size:
            # Lateral axis of rectangle i: its own half-width on it; rectangle j spans
            # (L_j |sin(psi_j - psi_i)| + W_j |cos(psi_j - psi_i)|) / 2 around its centre.
            length = np.array([v.LENGTH for v in everyone])
            width = np.array([v.WIDTH for v in everyone])
            normal = np.stack([-np.sin(heading[ii]), np.cos(heading[ii])], axis=1)
            rel = heading[jj] - heading[ii]
            gap = np.abs(np.vecdot(pos[jj] - pos[ii], normal)) - width[ii] / 2
            gap -= (length[jj] * np.abs(np.sin(rel)) + width[jj] * np.abs(np.cos(rel))) / 2
            velocity = speed[:, None] * np.stack([np.cos(heading), np.sin(heading)], axis=1)
            sweep = np.abs(np.vecdot((velocity[ii] - velocity[jj]) * dt, normal))
            must = gap - sweep <= MARGIN
            ii, jj = ii[must], jj[must]
        for i, j in zip(ii.tolist(), jj.tolist(), strict=True):  # stock order: i, then j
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
