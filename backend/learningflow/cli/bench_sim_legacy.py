"""The surrounding-traffic stepping on main before issue 15, kept runnable for `bench sim` only.

`bench sim` and `bench train` time it against today's batched stepping in the same invocation
(`ratio_vs_current_merging_high`); the product never uses it. Bodies as they were (pruned
neighbour search and collisions, scalar clipping), results identical to the stock classes.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

import gymnasium as gym
import numpy as np
from highway_env import utils
from highway_env.road.lane import AbstractLane, StraightLane
from highway_env.road.road import Road
from highway_env.vehicle.behavior import IDMVehicle
from highway_env.vehicle.kinematics import Vehicle
from highway_env.vehicle.objects import Landmark

from learningflow.sim.envs import ENV_IDS
from learningflow.sim.envs.fastroad import MARGIN, FastRoadNetwork
from learningflow.sim.envs.merging import MergingEnv
from learningflow.sim.envs.overtaking import OvertakingEnv


def clip(x, lo, hi):
    """np.clip for scalars (same value, NaN passes through)."""
    return lo if x < lo else hi if x > hi else x


class LegacyIDMVehicle(IDMVehicle):
    """Same behaviour as `IDMVehicle`, cheaper scalar clipping."""

    def act(self, action=None):
        if self.crashed:
            return
        action = {}
        self.follow_road()  # lateral: MOBIL
        if self.enable_lane_change:
            self.change_lane_policy()
        action["steering"] = clip(
            self.steering_control(self.target_lane_index), -self.MAX_STEERING_ANGLE, self.MAX_STEERING_ANGLE
        )
        front_vehicle, rear_vehicle = self.road.neighbour_vehicles(self, self.lane_index)
        action["acceleration"] = self.acceleration(  # longitudinal: IDM
            ego_vehicle=self, front_vehicle=front_vehicle, rear_vehicle=rear_vehicle
        )
        if self.lane_index != self.target_lane_index:  # changing lane: respect both lanes
            front_vehicle, rear_vehicle = self.road.neighbour_vehicles(self, self.target_lane_index)
            target_idm_acceleration = self.acceleration(
                ego_vehicle=self, front_vehicle=front_vehicle, rear_vehicle=rear_vehicle
            )
            action["acceleration"] = min(action["acceleration"], target_idm_acceleration)
        action["acceleration"] = clip(action["acceleration"], -self.ACC_MAX, self.ACC_MAX)
        Vehicle.act(self, action)  # skip ControlledVehicle.act(), as the stock class does

    def steering_control(self, target_lane_index) -> float:
        target_lane = self.road.network.get_lane(target_lane_index)
        lane_coords = target_lane.local_coordinates(self.position)
        lane_next_coords = lane_coords[0] + self.speed * self.TAU_PURSUIT
        lane_future_heading = target_lane.heading_at(lane_next_coords)
        # lateral position -> lateral speed -> heading reference -> heading rate -> steering
        lateral_speed_command = -self.KP_LATERAL * lane_coords[1]
        heading_command = np.arcsin(clip(lateral_speed_command / utils.not_zero(self.speed), -1, 1))
        heading_ref = lane_future_heading + clip(heading_command, -np.pi / 4, np.pi / 4)
        heading_rate_command = self.KP_HEADING * utils.wrap_to_pi(heading_ref - self.heading)
        slip_angle = np.arcsin(clip(self.LENGTH / 2 / utils.not_zero(self.speed) * heading_rate_command, -1, 1))
        steering_angle = np.arctan(2 * np.tan(slip_angle))
        return float(clip(steering_angle, -self.MAX_STEERING_ANGLE, self.MAX_STEERING_ANGLE))

    def acceleration(self, ego_vehicle, front_vehicle=None, rear_vehicle=None) -> float:
        if not ego_vehicle or not isinstance(ego_vehicle, Vehicle):
            return 0
        ego_target_speed = getattr(ego_vehicle, "target_speed", 0)
        if ego_vehicle.lane and ego_vehicle.lane.speed_limit is not None:
            ego_target_speed = clip(ego_target_speed, 0, ego_vehicle.lane.speed_limit)
        acceleration = self.COMFORT_ACC_MAX * (
            1 - np.power(max(ego_vehicle.speed, 0) / abs(utils.not_zero(ego_target_speed)), self.DELTA)
        )
        if front_vehicle:
            d = ego_vehicle.lane_distance_to(front_vehicle)
            acceleration -= self.COMFORT_ACC_MAX * np.power(
                self.desired_gap(ego_vehicle, front_vehicle) / utils.not_zero(d), 2
            )
        return acceleration


class LegacyRoad(Road):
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


class LegacyMergingEnv(MergingEnv):
    """Merging stepped the old way (bench only)."""

    road_class = LegacyRoad
    traffic_class = LegacyIDMVehicle


class LegacyOvertakingEnv(OvertakingEnv):
    """Overtaking stepped the old way (bench only)."""

    road_class = LegacyRoad
    traffic_class = LegacyIDMVehicle


LEGACY_ENVS = {"merging": LegacyMergingEnv, "overtaking": LegacyOvertakingEnv}


@contextmanager
def legacy_envs() -> Iterator[None]:
    """While inside, `gym.make` of a scenario id builds it with the old stepping (this process only).

    An env built inside keeps the old stepping after the block; `bench train` builds its in-process
    legacy vec env and evaluation envs inside one.
    """
    saved = {}
    for scenario, cls in LEGACY_ENVS.items():
        spec = gym.registry[ENV_IDS[scenario]]
        saved[scenario], spec.entry_point = spec.entry_point, cls
    try:
        yield
    finally:
        for scenario, entry_point in saved.items():
            gym.registry[ENV_IDS[scenario]].entry_point = entry_point
