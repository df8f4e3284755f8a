"""Edge cases the compiled traffic must get right too: each built road is driven by stock `Road` + `IDMVehicle`
and by `FastRoad` + `FastIDMVehicle`, with the same mid-run changes, and compared after every sub-step (==)."""

from __future__ import annotations

import numpy as np
import pytest
from highway_env.road.lane import SineLane, StraightLane
from highway_env.road.road import Road, RoadNetwork
from highway_env.vehicle.behavior import IDMVehicle
from highway_env.vehicle.kinematics import Vehicle
from learningflow.sim.envs.fastidm import FastIDMVehicle
from learningflow.sim.envs.fastroad import FastRoad, FastRoadNetwork
from learningflow.sim.envs.path import LanePath


def states(road) -> list:
    return [
        (*map(float, v.position), float(v.heading), float(v.speed), v.lane_index, v.target_lane_index, v.crashed)
        if hasattr(v, "target_lane_index")
        else (*map(float, v.position), float(v.heading), float(v.speed), v.lane_index, v.crashed)
        for v in road.vehicles
    ]


def drive_both(build, steps: int = 60, change=None) -> tuple[list, list]:
    """Sub-step states of the stock and the fast road built by `build(road_cls, idm_cls)`, `change(road, t)` first."""
    logs = []
    for road_cls, idm_cls in ((Road, IDMVehicle), (FastRoad, FastIDMVehicle)):
        road, log = build(road_cls, idm_cls), []
        for t in range(steps):
            if change:
                change(road, t)
            road.act()
            road.step(1 / 15)
            log.append(states(road))
        logs.append(log)
    return logs[0], logs[1]


def overtaker(road_cls, idm_cls):
    """A fast IDM vehicle behind a slow one on a 3-lane road: MOBIL wants to pass."""
    road = road_cls(network=RoadNetwork.straight_road_network(3, length=1000.0, speed_limit=25.0))
    road.vehicles.append(idm_cls(road, [60.0, 0.0], 0.0, 15.0, target_speed=25.0))
    road.vehicles.append(idm_cls(road, [85.0, 0.0], 0.0, 8.0, target_speed=8.0))
    return road


def restyle(road, t):
    if t == 5:
        road.vehicles[0].TIME_WANTED, road.vehicles[0].DISTANCE_WANTED = 3.0, 20.0


def lower_limits(road, t):
    if t == 5:
        for lane in road.network.lanes_list():
            lane.speed_limit = 5.0


def forbid_middle_lane(road, t):
    if t == 3:
        road.network.graph["0"]["1"][1].forbidden = True


def softer_exponent(road, t):
    if t == 3:
        for v in road.vehicles:
            v.DELTA = 2.0


@pytest.mark.parametrize("change", [restyle, lower_limits, forbid_middle_lane, softer_exponent])
def test_parameters_and_lanes_changed_mid_run_are_read_again(change):
    stock, fast = drive_both(overtaker, change=change)
    assert fast == stock


def test_a_collision_push_out_counts_before_the_lane_lookup():
    """Two overlapping cars near a lane boundary: the push-out moves one across it before its lane is found."""

    def build(road_cls, _):
        road = road_cls(network=RoadNetwork.straight_road_network(3, length=500.0, speed_limit=25.0))
        road.vehicles += [Vehicle(road, [100.0, 2.05], 0.0, 20.0), Vehicle(road, [100.0, 3.6], 0.0, 20.0)]
        return road

    stock, fast = drive_both(build, steps=3)
    assert fast == stock
    assert stock[0][0][-1]  # they crashed


def test_a_vehicle_among_the_objects_and_a_growing_network_leave_the_batch_exact():
    def build(road_cls, idm_cls):
        road = overtaker(road_cls, idm_cls)
        parked = Vehicle(road, [42.0, 4.0], 0.0, 15.0)  # a Vehicle kept in road.objects, behind in lane 1
        parked.target_speed = 15.0
        road.objects.append(parked)
        return road

    assert drive_both(build)[1] == drive_both(build)[0]

    def short_road(road_cls, idm_cls):
        road = road_cls(network=RoadNetwork.straight_road_network(2, length=100.0))
        road.vehicles.append(idm_cls(road, [60.0, 0.0], 0.0, 20.0, target_speed=20.0))
        road.vehicles.append(idm_cls(road, [20.0, 4.0], 0.0, 20.0, target_speed=20.0))
        return road

    def extend(road, t):
        if t == 2:  # a next road appears while the same vehicles drive: lane ends must see it
            for i in range(2):
                road.network.add_lane("1", "2", StraightLane([100.0, 4.0 * i], [400.0, 4.0 * i]))

    stock, fast = drive_both(short_road, change=extend)
    assert fast == stock
    assert stock[-1][0][-3] == ("1", "2", 0)  # the leader followed onto the new road


def test_closest_lane_bound_holds_for_a_sine_lane_of_negative_amplitude():
    net = RoadNetwork()
    net.add_lane("a", "b", SineLane([0, 0], [500, 0], -3.0, 2 * np.pi / 100, 0.0))
    net.add_lane("a", "b", StraightLane([0, 5.5], [500, 5.5]))
    fast = FastRoadNetwork.from_network(net)
    points = np.random.default_rng(4).uniform([0, -6], [500, 9], size=(400, 2))
    state = np.zeros((len(points), 3))
    state[:, :2] = points
    lanes = fast.indexed_lanes()
    assert [lanes[k][0] for k in fast.closest_rows(state)] == [net.get_closest_lane_index(p, 0.0) for p in points]


def test_a_vehicle_with_its_own_action_clipping_steps_on_its_own():
    class Capped(Vehicle):
        def clip_actions(self):
            super().clip_actions()
            self.action["acceleration"] = min(self.action["acceleration"], 0.5)

    def build(road_cls, _):
        road = road_cls(network=RoadNetwork.straight_road_network(3, length=1000.0))
        v = Capped(road, [10.0, 0.0], 0.0, 10.0)
        v.action = {"steering": 0.0, "acceleration": 3.0}
        road.vehicles.append(v)
        return road

    stock, fast = drive_both(build, steps=5)
    assert fast == stock


def test_an_empty_horizon_on_a_multi_lane_path():
    net = RoadNetwork.straight_road_network(2, length=100.0)
    net.add_lane("1", "2", StraightLane([100, 0], [200, 0]))
    path = LanePath([net.get_lane(("0", "1", 0)), net.get_lane(("1", "2", 0))], [("0", "1", 0), ("1", "2", 0)])
    xy, psi = path.positions_headings(np.zeros(0), np.zeros(0))
    assert xy.shape == (0, 2) and psi.shape == (0,)
