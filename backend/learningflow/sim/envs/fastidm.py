"""highway-env's IDM/MOBIL vehicle reading lane coordinates and velocities from the road's frame.

The bodies are the stock ones (highway-env 1.12) with two substitutions that leave every value
identical: lane coordinates, directions and velocities come from the sub-step's `Frame` (the
same expressions, computed once for all vehicles) instead of being recomputed per call, and
scalar clipping uses min/max instead of `np.clip` (clipping does no rounding; `np.clip` on a
float costs microseconds of dispatch). On a stock `Road` (no frame) it behaves as the stock
class. tests/sim/test_traffic_equivalence.py compares whole trajectories with the stock classes.
"""

from __future__ import annotations

import math

import numpy as np
from highway_env import utils
from highway_env.vehicle.behavior import IDMVehicle
from highway_env.vehicle.kinematics import Vehicle

QUARTER_PI, TWO_PI = np.pi / 4, 2 * np.pi  # the stock code's clip and wrap_to_pi constants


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
        speed = self.speed
        speed_nz = utils.not_zero(speed)
        lane_future_heading = float(target_lane.heading_at(lane_coords[0] + speed * self.TAU_PURSUIT))
        # lateral position -> lateral speed -> heading reference -> heading rate -> steering.
        # (Python floats from here: the same IEEE operations as numpy scalars, `%` included.)
        lateral_speed_command = -self.KP_LATERAL * lane_coords[1]
        heading_command = float(np.arcsin(clip(lateral_speed_command / speed_nz, -1, 1)))
        heading_ref = lane_future_heading + clip(heading_command, -QUARTER_PI, QUARTER_PI)
        heading_rate_command = self.KP_HEADING * ((heading_ref - self.heading + math.pi) % TWO_PI - math.pi)
        slip_angle = np.arcsin(clip(self.LENGTH / 2 / speed_nz * heading_rate_command, -1, 1))
        steering_angle = float(np.arctan(2 * np.tan(slip_angle)))
        return clip(steering_angle, -self.MAX_STEERING_ANGLE, self.MAX_STEERING_ANGLE)

    def acceleration(self, ego_vehicle, front_vehicle=None, rear_vehicle=None) -> float:
        if not ego_vehicle or not isinstance(ego_vehicle, Vehicle):
            return 0
        ego_target_speed = getattr(ego_vehicle, "target_speed", 0)
        lane = ego_vehicle.lane
        if lane and lane.speed_limit is not None:
            ego_target_speed = clip(ego_target_speed, 0, lane.speed_limit)
        speed = ego_vehicle.speed
        # Free road: a_max (1 - (v / v0)^delta).
        acceleration = self.COMFORT_ACC_MAX * (
            1 - np.power(max(speed, 0) / abs(utils.not_zero(ego_target_speed)), self.DELTA)
        )
        if front_vehicle:
            frame = self._frame()
            i = frame.index.get(id(ego_vehicle)) if frame is not None else None
            j = frame.index.get(id(front_vehicle)) if frame is not None else None
            if i is None or j is None:
                d = ego_vehicle.lane_distance_to(front_vehicle)
                gap = self.desired_gap(ego_vehicle, front_vehicle)
            else:
                s = frame.coords(lane).s
                d = s[j] - s[i]  # ego.lane_distance_to(front)
                # Desired gap s* = d0 + v T + v dv / (2 sqrt(a b)), dv the closing speed.
                ab = -self.COMFORT_ACC_MAX * self.COMFORT_ACC_MIN
                gap = self.DISTANCE_WANTED + speed * self.TIME_WANTED + speed * frame.closing(i, j) / (2 * np.sqrt(ab))
            acceleration -= self.COMFORT_ACC_MAX * np.power(gap / utils.not_zero(d), 2)  # (s* / d)^2
        return acceleration

    def desired_gap(self, ego_vehicle, front_vehicle=None, projected: bool = True) -> float:
        d0 = self.DISTANCE_WANTED
        tau = self.TIME_WANTED
        ab = -self.COMFORT_ACC_MAX * self.COMFORT_ACC_MIN
        frame = self._frame()
        i = frame.index.get(id(ego_vehicle)) if frame is not None else None
        j = frame.index.get(id(front_vehicle)) if frame is not None else None
        if not projected:
            dv = ego_vehicle.speed - front_vehicle.speed
        elif i is None or j is None:
            dv = np.dot(ego_vehicle.velocity - front_vehicle.velocity, ego_vehicle.direction)
        else:
            dv = frame.closing(i, j)
        return d0 + ego_vehicle.speed * tau + ego_vehicle.speed * dv / (2 * np.sqrt(ab))
