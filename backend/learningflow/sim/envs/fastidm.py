"""highway-env's IDM/MOBIL vehicle reading lane coordinates and velocities from the road's frame.

The bodies are the stock ones (highway-env 1.12) with two substitutions that leave every value
identical: lane coordinates, directions and velocities come from the sub-step's `Frame` (the
same expressions, computed once for all vehicles) instead of being recomputed per call, and
scalar clipping uses min/max instead of `np.clip` (clipping does no rounding; `np.clip` on a
float costs microseconds of dispatch). On a stock `Road` (no frame) it behaves as the stock
class. tests/sim/test_traffic_equivalence.py compares whole trajectories with the stock classes.
"""

from __future__ import annotations

from operator import attrgetter

import numpy as np
from highway_env import utils
from highway_env.vehicle.behavior import IDMVehicle
from highway_env.vehicle.kinematics import Vehicle


def clip(x, lo, hi):
    """np.clip for scalars (same value, NaN passes through)."""
    return lo if x < lo else hi if x > hi else x


class FastIDMVehicle(IDMVehicle):
    """Same behaviour as `IDMVehicle`; cheap on a `FastRoad`."""

    def _frame(self):
        return getattr(self.road, "frame", None)

    def _s(self, lane, entity) -> float:
        """`lane.local_coordinates(entity.position)[0]`, from the frame when there is one."""
        frame = self._frame()
        return frame.s_of(lane, entity) if frame is not None else lane.local_coordinates(entity.position)[0]

    def act(self, action=None):
        if self.crashed:
            return
        action = {}
        self.decide_lane()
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

    def decide_lane(self) -> None:
        """Lateral decision of `act`: follow the road, then MOBIL (reads others' lane targets)."""
        self.follow_road()
        if self.enable_lane_change:
            self.change_lane_policy()

    def follow_road(self) -> None:
        """At the end of a lane, switch to the next one (stock `after_end` test)."""
        lane = self.road.network.get_lane(self.target_lane_index)
        if self._s(lane, self) > lane.length - lane.VEHICLE_LENGTH / 2:  # lane.after_end(position)
            self.target_lane_index = self.road.network.next_lane(
                self.target_lane_index, route=self.route, position=self.position, np_random=self.road.np_random
            )

    def lane_distance_to(self, other, lane=None) -> float:
        if not other:
            return np.nan
        lane = lane or self.lane
        return self._s(lane, other) - self._s(lane, self)

    def steering_control(self, target_lane_index) -> float:
        target_lane = self.road.network.get_lane(target_lane_index)
        frame = self._frame()
        lane_coords = target_lane.local_coordinates(self.position) if frame is None else frame.sr_of(target_lane, self)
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
            lane = ego_vehicle.lane
            d = self._s(lane, front_vehicle) - self._s(lane, ego_vehicle)  # ego.lane_distance_to(front)
            acceleration -= self.COMFORT_ACC_MAX * np.power(
                self.desired_gap(ego_vehicle, front_vehicle) / utils.not_zero(d), 2
            )
        return acceleration

    def desired_gap(self, ego_vehicle, front_vehicle=None, projected: bool = True) -> float:
        d0 = self.DISTANCE_WANTED
        tau = self.TIME_WANTED
        ab = -self.COMFORT_ACC_MAX * self.COMFORT_ACC_MIN
        if projected:
            frame = self._frame()
            if frame is not None:
                dv = np.dot(frame.velocity(ego_vehicle) - frame.velocity(front_vehicle), frame.direction(ego_vehicle))
            else:
                dv = np.dot(ego_vehicle.velocity - front_vehicle.velocity, ego_vehicle.direction)
        else:
            dv = ego_vehicle.speed - front_vehicle.speed
        return d0 + ego_vehicle.speed * tau + ego_vehicle.speed * dv / (2 * np.sqrt(ab))



def not_zero(x: np.ndarray, eps: float = 1e-2) -> np.ndarray:
    """`utils.not_zero` on an array."""
    return np.where(np.abs(x) > eps, x, np.where(x >= 0, eps, -eps))


PARAMS = (  # per-vehicle attributes batch_act reads, as the columns of one array
    "speed", "heading", "target_speed", "COMFORT_ACC_MAX", "COMFORT_ACC_MIN", "DELTA", "DISTANCE_WANTED",
    "TIME_WANTED", "ACC_MAX", "TAU_PURSUIT", "KP_LATERAL", "KP_HEADING", "LENGTH", "MAX_STEERING_ANGLE",
)  # fmt: skip


_params = attrgetter(*PARAMS)


def _clip(x: np.ndarray, lo, hi) -> np.ndarray:
    """np.clip without its Python-level dispatch (same values)."""
    return np.minimum(np.maximum(x, lo), hi)


def _idm(p: np.ndarray, rows: list[int] | slice, frame, ego: list[int], front: list[int], d: list[float]):
    """`acceleration(ego_vehicle=self, front_vehicle=front)` of the vehicles `rows` of `p`.

    `ego`/`front`: frame indices (front -1 = none); `d`: the lane distance to the front one.
    """
    speed, target, a_max, a_min, delta, d0, tau = p[rows][:, [0, 2, 3, 4, 5, 6, 7]].T
    limit = p[rows, len(PARAMS)]
    # The target speed clipped to the lane's speed limit (NaN: the lane has none).
    target = np.where(np.isnan(limit), target, _clip(target, 0, np.where(np.isnan(limit), 0, limit)))
    # Free road: a_max (1 - (v / v0)^delta).
    acc = a_max * (1 - np.power(np.maximum(speed, 0) / np.abs(not_zero(target)), delta))
    has = np.array(front) >= 0
    if has.any():
        direction, vel = frame.directions()
        f = np.where(has, front, ego)
        dv = np.vecdot(vel[ego] - vel[f], direction[ego])  # closing speed along the ego heading
        # Desired gap s* = d0 + v T + v dv / (2 sqrt(a b)); interaction term a_max (s* / d)^2.
        gap = d0 + speed * tau + speed * dv / (2 * np.sqrt(-a_max * a_min))
        acc = np.where(has, acc - a_max * np.power(gap / not_zero(np.array(d)), 2), acc)
    return acc


def batch_act(vehicles: list[FastIDMVehicle], frame) -> None:
    """The rest of `FastIDMVehicle.act` for vehicles whose lane decisions are made: numpy rows.

    Steering (the stock pursuit cascade) and IDM acceleration, with the lane-change minimum
    and the clipping; the same expressions as the scalar methods, element by element.
    """
    ego = [frame.index[id(v)] for v in vehicles]
    p = np.array(
        [(*_params(v), np.nan if v.lane.speed_limit is None else v.lane.speed_limit) for v in vehicles], dtype=float
    )
    speed, heading = p[:, 0], p[:, 1]
    tau, kp_lat, kp_heading, length, max_steer = p[:, 9:14].T
    # Steering: lateral position -> lateral speed -> heading reference -> heading rate -> steering.
    network = vehicles[0].road.network
    targets = [network.get_lane(v.target_lane_index) for v in vehicles]
    sr = [frame.sr_of(lane, v) for lane, v in zip(targets, vehicles, strict=True)]
    s_t, r_t = np.array(sr).T
    s_next = (s_t + speed * tau).tolist()
    future_heading = np.array([lane.heading_at(s) for lane, s in zip(targets, s_next, strict=True)], dtype=float)
    lateral_speed_command = -kp_lat * r_t
    v_nz = not_zero(speed)
    heading_command = np.arcsin(_clip(lateral_speed_command / v_nz, -1, 1))
    heading_ref = future_heading + _clip(heading_command, -np.pi / 4, np.pi / 4)
    heading_rate_command = kp_heading * ((heading_ref - heading + np.pi) % (2 * np.pi) - np.pi)  # wrap_to_pi
    slip_angle = np.arcsin(_clip(length / 2 / v_nz * heading_rate_command, -1, 1))
    steering = _clip(np.arctan(2 * np.tan(slip_angle)), -max_steer, max_steer).tolist()
    # Longitudinal: IDM behind the front vehicle of the current lane, and of the target lane
    # while changing lane (the smaller of the two).
    acc = _idm(p, slice(None), frame, ego, *_fronts(vehicles, frame, ego, [v.lane_index for v in vehicles]))
    changing = [i for i, v in enumerate(vehicles) if v.lane_index != v.target_lane_index]
    if changing:
        sub, sub_ego = [vehicles[i] for i in changing], [ego[i] for i in changing]
        fronts = _fronts(sub, frame, sub_ego, [v.target_lane_index for v in sub])
        acc[changing] = np.minimum(acc[changing], _idm(p, changing, frame, sub_ego, *fronts))
    acc_max = p[:, 8]
    acc = _clip(acc, -acc_max, acc_max).tolist()
    for i, v in enumerate(vehicles):
        v.action = {"steering": steering[i], "acceleration": acc[i]}


def _fronts(vehicles: list, frame, ego: list[int], lane_indices: list) -> tuple[list[int], list[float]]:
    """Front vehicle (frame index, -1 = none) on the given lanes, and the distance on `v.lane`."""
    front, d = [], []
    for v, k, lane_index in zip(vehicles, ego, lane_indices, strict=True):
        found = v.road.neighbour_vehicles(v, lane_index)[0]
        if found is None:
            front.append(-1)
            d.append(1.0)
            continue
        j = frame.index[id(found)]
        s = frame.coords(v.lane).s
        front.append(j)
        d.append(s[j] - s[k])
    return front, d
