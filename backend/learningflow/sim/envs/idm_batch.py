"""All surrounding IDM vehicles of a sub-step decide at once: numba for the arithmetic, numpy for the transcendentals.

`FastRoad.act` hands each run of consecutive `FastIDMVehicle`s to `IDMBatch.act`, which does
what their stock `act()` calls would, in the same vehicle order and with the same bits. The
phases alternate between `idm_kernel` (every +, -, *, / and decision) and numpy (every sin,
cos, arcsin, arctan, tan and power, whose bits numba's libm does not reproduce): lane
coordinates, then sine-lane offsets and IDM speed ratios, then the power, then every lane
change and acceleration, then the steering chain. A vehicle reaching the end of its target lane
goes through its own stock `follow_road` (route bookkeeping, randomness) in the middle of the
run. Anything the arrays cannot express (another lane type, a lane index outside the network, a
subclass overriding a method, per-vehicle IDM exponents) makes the vehicles act one by one.
"""

from __future__ import annotations

import math

import numpy as np
from highway_env.road.lane import SineLane
from highway_env.vehicle.controller import ControlledVehicle
from highway_env.vehicle.kinematics import Vehicle
from highway_env.vehicle.objects import Landmark, RoadObject

from learningflow.sim.envs import idm_kernel as K
from learningflow.sim.envs.fastidm import FastIDMVehicle
from learningflow.sim.envs.frame import positions
from learningflow.sim.envs.numpy_dot import DOT_ORDER

# Methods whose stock bodies the batch reproduces: a subclass overriding one acts alone.
REPRODUCED = (
    "act", "follow_road", "change_lane_policy", "mobil", "acceleration", "desired_gap", "steering_control",
    "lane_distance_to",
)  # fmt: skip
PARAMS = (  # vehicle float columns DW..TAU..KP_HEAD of idm_kernel, from the vehicles' attributes
    "DISTANCE_WANTED", "TIME_WANTED", "COMFORT_ACC_MIN", "POLITENESS", "LANE_CHANGE_MIN_ACC_GAIN",
    "LANE_CHANGE_MAX_BRAKING_IMPOSED", "LANE_CHANGE_DELAY", "ACC_MAX", "TAU_PURSUIT", "KP_LATERAL", "KP_HEADING",
)  # fmt: skip


def batchable(vehicle) -> bool:
    """Acts through the stock IDM/MOBIL bodies the batch reproduces."""
    cls = type(vehicle)
    return all(getattr(cls, m) is getattr(FastIDMVehicle, m) for m in REPRODUCED)


class LaneColumns:
    """The network's lanes, all straight or sine, as the kernel's row matrices (built once per network)."""

    def __init__(self, indexed_lanes: list, graph: dict) -> None:
        indices, lanes = [ix for ix, _ in indexed_lanes], [lane for _, lane in indexed_lanes]
        self.index_of = dict(enumerate(indices))  # row -> lane index tuple
        self.row_of = {ix: row for row, ix in self.index_of.items()}
        segments = {ab: n for n, ab in enumerate(dict.fromkeys(ix[:2] for ix in indices))}
        get = self.row_of.get
        self.ints = np.array(
            [
                (
                    segments[(a, b)],
                    i,
                    get((a, b, i - 1), -1),
                    get((a, b, i + 1), -1),
                    bool(lane.forbidden),
                    b not in graph,
                )
                for (a, b, i), lane in indexed_lanes
            ],
            dtype=np.int64,
        ).reshape(-1, 6)
        rows = []
        for lane in lanes:
            sine = type(lane) is SineLane
            rows.append(
                (
                    *lane.start,
                    *lane.direction,
                    *lane.direction_lateral,
                    lane.width,
                    lane.length,
                    lane.VEHICLE_LENGTH,
                    lane.heading,
                    sine,
                    lane.amplitude if sine else 0.0,
                    lane.pulsation if sine else 0.0,
                    lane.phase if sine else 0.0,
                    math.nan if lane.speed_limit is None else lane.speed_limit,
                )  # fmt: skip
            )
        self.floats = np.array(rows, dtype=float).reshape(-1, 15)
        self.lanes = lanes
        # heading_at on a sine lane: + arctan(A w cos(w s + phi)), A w as the stock code multiplies it
        self.has_sine = any(type(lane) is SineLane for lane in lanes)
        self.amp_puls = np.array([lane.amplitude * lane.pulsation if type(lane) is SineLane else 0.0 for lane in lanes])

    def refresh(self) -> None:
        """Re-read the lane attributes a scenario may change after building the road (speed limit, forbidden)."""
        lanes = self.lanes
        self.floats[:, K.LIMIT] = [math.nan if lane.speed_limit is None else lane.speed_limit for lane in lanes]
        self.ints[:, K.FORBIDDEN] = [bool(lane.forbidden) for lane in lanes]


class RunConstants:
    """One run's vehicles this sub-step: entity indices and IDM/MOBIL/steering parameters (read every time)."""

    def __init__(self, run: list, position: dict) -> None:
        self.cam, self.delta = run[0].COMFORT_ACC_MAX, run[0].DELTA
        params = [[getattr(v, name) for name in PARAMS] + [v.LENGTH / 2, 0.0] for v in run]
        self.vf = np.array(params, dtype=float)  # + HALF_LENGTH, TIMER (set by `act`)
        self.vi = np.array([(position[id(v)], 0, bool(v.enable_lane_change), -1, 0) for v in run], dtype=np.int64)
        self.max_steering = [float(v.MAX_STEERING_ANGLE) for v in run]

    @classmethod
    def of(cls, run: list, position: dict) -> RunConstants | None:
        """None when the vehicles' free-road terms differ (they are computed per entity, not per caller)."""
        cam, delta = run[0].COMFORT_ACC_MAX, run[0].DELTA
        if any(v.COMFORT_ACC_MAX != cam or v.DELTA != delta for v in run):
            return None
        return cls(run, position)


def _entity_key(road) -> tuple:
    """What the batch's entity tables depend on: who is on the road, of which class, vehicle or object."""
    return len(road.vehicles), tuple((id(e), type(e)) for e in road.vehicles + road.objects)


_STOCK_VIEWS: dict[type, bool] = {}


def stock_views(entity) -> bool:
    """Its class reads as the kernel assumes: stock `direction`, `velocity`, `lane_distance_to` (cached per class)."""
    cls = type(entity)
    found = _STOCK_VIEWS.get(cls)
    if found is None:
        base = Vehicle if issubclass(cls, Vehicle) else RoadObject
        found = cls.direction is base.direction and cls.velocity is base.velocity
        if issubclass(cls, Vehicle):
            found = found and cls.lane_distance_to in (Vehicle.lane_distance_to, FastIDMVehicle.lane_distance_to)
        _STOCK_VIEWS[cls] = found
    return found


class IDMBatch:
    """The kernel's view of one road's entities; rebuilt whenever the road's entities or their classes change."""

    def __init__(self, road, columns: LaneColumns, entities: list) -> None:
        self.road, self.columns, self.entities = road, columns, entities
        self.key = _entity_key(road)
        self.n_vehicles = len(road.vehicles)
        self.eb = np.array(
            [(not isinstance(e, Landmark), isinstance(e, Vehicle), isinstance(e, ControlledVehicle)) for e in entities],
            dtype=bool,
        ).reshape(-1, 3)
        self.controlled = self.eb[: self.n_vehicles, K.IS_CONTROLLED].tolist()
        self.position = {id(e): k for k, e in enumerate(entities)}

    @classmethod
    def for_road(cls, road) -> IDMBatch | None:
        """The road's batch, or None when the arrays cannot express it: lanes other than straight or sine ones,
        neighbours over connected lanes, a vehicle among the road's objects, an entity class with its own views,
        a numpy whose np.dot the kernels cannot reproduce."""
        network = road.network
        lanes_of = getattr(network, "indexed_lanes", None)
        if lanes_of is None or road.neighbour_vehicles_connected_lanes or DOT_ORDER is None:
            return None
        lanes = lanes_of()
        columns = getattr(network, "_lane_columns", None)
        if columns is None or columns[0] is not lanes:  # built once per set of lanes (add_lane starts a new one)
            if not network.lane_table().complete:
                return None
            columns = network._lane_columns = (lanes, LaneColumns(lanes, network.graph))
        batch = getattr(road, "_idm_batch", None)
        if batch is None or batch.columns is not columns[1] or batch.key != _entity_key(road):
            entities = road.vehicles + road.objects
            if any(isinstance(o, Vehicle) for o in road.objects) or not all(stock_views(e) for e in entities):
                return None
            batch = road._idm_batch = cls(road, columns[1], entities)
        batch.columns.refresh()
        return batch

    def act(self, run: list) -> bool:
        """Decide (stock `act`) every vehicle of `run`, in order; False if the arrays cannot (nothing changed)."""
        const = RunConstants.of(run, self.position)
        if const is None:
            return False
        cols, entities, n = self.columns, self.entities, self.n_vehicles
        row_of, vehicles = cols.row_of, entities[:n]
        lanes = [row_of.get(v.lane_index, -2) for v in vehicles]
        targets = [
            row_of.get(v.target_lane_index, -2) if c else -1 for v, c in zip(vehicles, self.controlled, strict=True)
        ]
        if min(lanes, default=0) < -1 or min(targets, default=0) < -1:
            return False  # a lane index the network's table does not hold
        ei = np.full((len(entities), 2), -1, dtype=np.int64)
        ei[:n, K.LANE], ei[:n, K.TARGET] = lanes, targets
        ef = np.empty((len(entities), 7))
        ef[:, : K.SPEED] = positions(entities)
        ef[:, K.SPEED : K.DX] = [(e.speed, e.heading) for e in entities]
        psi = ef[:, K.PSI]
        ef[:, K.DX], ef[:, K.DY] = np.cos(psi), np.sin(psi)  # stock `direction`
        lf = cols.floats
        shape = (lf.shape[0], len(entities))
        s_all, lat_all, wave = np.empty(shape), np.empty(shape), np.empty(shape)
        K.lane_coordinates(ef, lf, s_all, lat_all, wave)
        ratio = np.zeros(len(entities))
        target_speed = np.array([float(getattr(v, "target_speed", 0)) for v in vehicles])
        sin_wave = np.sin(wave) if cols.has_sine else wave  # (unread on straight lanes)
        K.sine_offsets_and_speed_ratios(lf, ef, ei, lat_all, sin_wave, target_speed, ratio, n)
        ef[:, K.POWER] = np.power(ratio, const.delta)
        vf, vi = const.vf, const.vi
        vf[:, K.TIMER] = [v.timer for v in run]
        vi[:, K.CRASHED :] = [(v.crashed, v.enable_lane_change, route_lane(v), bool(v.route)) for v in run]
        out = np.zeros((len(run), 3))
        start, follow_done = 0, False
        while (
            k := K.decide(start, follow_done, vf, vi, const.cam, ef, self.eb, ei, lf, cols.ints, s_all, lat_all, n, out)
        ) >= 0:
            v, e = run[k], vi[k, K.ENT]  # past the end of its target lane: its own follow_road picks the next one
            v.follow_road()
            ei[e, K.TARGET] = row_of.get(v.target_lane_index, -2)
            if ei[e, K.TARGET] < 0:
                raise RuntimeError(f"next lane {v.target_lane_index} is not in the road network's table")
            vi[k, K.ROUTE_LANE], vi[k, K.HAS_ROUTE] = route_lane(v), bool(v.route)
            start, follow_done = k, True
        targets = ei[vi[:, K.ENT], K.TARGET]
        wave_heading = np.arctan(cols.amp_puls[targets] * np.cos(out[:, K.WAVE])) if cols.has_sine else out[:, K.WAVE]
        arc2 = np.zeros(len(run))
        K.heading_rates(vf, vi, ef, ei, lf, np.arcsin(out[:, K.ARC1]), wave_heading, arc2)
        steering = np.arctan(2 * np.tan(np.arcsin(arc2))).tolist()
        acc, timer, index_of = out[:, K.ACC].tolist(), vf[:, K.TIMER].tolist(), cols.index_of
        for k, (v, target) in enumerate(zip(run, targets.tolist(), strict=True)):
            if v.crashed:
                continue
            v.target_lane_index = index_of[target]
            v.timer = timer[k]
            lim = const.max_steering[k]
            st = steering[k]
            v.action = {"steering": -lim if st < -lim else lim if st > lim else st, "acceleration": acc[k]}
        return True


def route_lane(v) -> int:
    """The lane number the planned route asks for (route[0][2]), -1 when it names none."""
    route = v.route
    return route[0][2] if route and route[0][2] is not None else -1
