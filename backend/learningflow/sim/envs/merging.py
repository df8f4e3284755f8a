"""On-ramp merging (paper IV-A): ego starts on the ramp, must merge and pass the merge section.

Road: highway-env's `MergeEnv` road (two main lanes, a ramp that becomes a merge lane ending at
a barrier at x = 310 m). Traffic: 0/2/4/8 IDM vehicles on the two main lanes nearest the ramp.
"""

from __future__ import annotations

from highway_env.envs.merge_env import MergeEnv

from learningflow.sim.envs.base import LearningFlowEnv
from learningflow.sim.envs.ego import EgoVehicle
from learningflow.sim.envs.path import LanePath
from learningflow.sim.envs.traffic import sample_positions, spawn, style_for

MAIN_ROUTE = [("a", "b"), ("b", "c"), ("c", "d")]
RAMP_ROUTE = [("j", "k", 0), ("k", "b", 0), ("b", "c", 2)]
RAMP_PATH = 2  # path ids: 0, 1 = main lanes (1 nearest the ramp), 2 = ramp + merge lane
MERGE_START, MERGE_END = 230.0, 310.0  # m, x range where the merge lane runs beside lane 1


class MergingEnv(LearningFlowEnv, MergeEnv):
    """Ego on a random ramp position; success = past GOAL_X on the main road."""

    SCENARIO = "merging"
    CONFIG_DEFAULTS = {"max_steps": 30, "speed_limit": 25.0}
    GOAL_X = 370.0  # m, 60 m past the end of the merge lane (where stock merge-v0 ends too)
    TARGET_PATH = 1  # the main-road lane the ego must join
    EGO_START_S = (20.0, 90.0)  # m, ramp arc length of the ego start
    EGO_START_SPEED = (15.0, 22.0)  # m/s
    TRAFFIC_SPAN = (-40.0, 200.0)  # m, traffic placed this far behind/ahead of the ego (x)
    TRAFFIC_SPEED = (0.8, 1.0)  # x v_limit
    MIN_GAP = 20.0  # m, between consecutive vehicles of one lane (centre to centre)
    MERGE_WINDOW = (MERGE_START, MERGE_END)  # m, x range where the ego may change between ramp and main road

    def _make_road(self) -> None:
        MergeEnv._make_road(self)
        if self.road_class is not type(self.road):  # same network and obstacle, faster road
            stock = self.road
            self.road = self.road_class(
                network=stock.network,
                road_objects=stock.objects,
                np_random=stock.np_random,
                record_history=stock.record_history,
                neighbour_vehicles_connected_lanes=False,
            )
            for obj in self.road.objects:
                obj.road = self.road
        net = self.road.network
        for lanes in net.graph.values():  # v_limit everywhere (IDM clips its target to it)
            for lane_list in lanes.values():
                for lane in lane_list:
                    lane.speed_limit = self.cfg.speed_limit
        self.paths = {
            i: LanePath([net.get_lane((a, b, i)) for a, b in MAIN_ROUTE], [(a, b, i) for a, b in MAIN_ROUTE])
            for i in (0, 1)
        }
        self.paths[RAMP_PATH] = LanePath([net.get_lane(ix) for ix in RAMP_ROUTE], RAMP_ROUTE)
        y = float(self.paths[self.TARGET_PATH].position(self.GOAL_X, 0.0)[1])
        self.destination = (self.GOAL_X, y, 0.0)
        self.route_length = self.GOAL_X
        self.start_path = RAMP_PATH

    def _make_vehicles(self) -> None:
        rng, road = self.np_random, self.road
        ramp = road.network.get_lane(RAMP_ROUTE[0])
        s = float(rng.uniform(*self.EGO_START_S))
        ego = EgoVehicle(
            road,
            ramp.position(s, 0.0),
            ramp.heading_at(s),
            float(rng.uniform(*self.EGO_START_SPEED)),
            target_lane_index=RAMP_ROUTE[0],
        )
        road.vehicles.append(ego)
        self.vehicle = ego
        n = self.vehicle_count
        per_lane = (n - n // 2, n // 2)  # alternate, lane 1 (nearest the ramp) gets the odd one
        lo, hi = (ego.position[0] + d for d in self.TRAFFIC_SPAN)
        for lane_id, count in zip((1, 0), per_lane, strict=True):
            path = self.paths[lane_id]
            for x in sample_positions(rng, count, max(lo, 0.0), hi, self.MIN_GAP):
                speed = float(rng.uniform(*self.TRAFFIC_SPEED)) * self.cfg.speed_limit
                lane_index = path.lane_index_at(x)
                lane = road.network.get_lane(lane_index)
                v = spawn(
                    road,
                    lane,
                    x - path.starts[path.lane_indices.index(lane_index)],
                    speed,
                    style_for(self.cell, rng),
                    self.traffic_class,
                    self.TRAFFIC_OVERRIDES,
                )
                v.plan_route_to("d")

    def lane_change_allowed(self, from_path: int, to_path: int) -> bool:
        """Ramp <-> main road only where the merge lane runs beside lane 1 (no barrier)."""
        if RAMP_PATH in (from_path, to_path):
            lo, hi = self.MERGE_WINDOW
            return lo <= float(self.vehicle.position[0]) <= hi
        return True

    def on_target_lane(self, path_id: int) -> bool:
        return path_id == self.TARGET_PATH


class MergingHardEnv(MergingEnv):
    """Merging made harder for the paper-difficulty calibration (docs/results.md): more traffic (`VEHICLE_COUNTS`)
    arriving from behind (100 m behind to 40 m ahead of the ego) in tight platoons, followers that brake at most
    3 m/s^2 for a car that cuts in, the merge allowed only on the last metres of the merge lane, and little time to
    reach the goal (the paper's "limited time and distance"), so waiting for a platoon to pass runs out of time. Same
    road, ego, reward and success as `merging`."""

    SCENARIO = "merging_hard"
    REWARD = "merging"
    CONFIG_DEFAULTS = {**MergingEnv.CONFIG_DEFAULTS, "max_steps": 26}  # s at 1 Hz: ~13.5 m/s mean over 350 m
    TRAFFIC_SPAN = (-100.0, 40.0)  # m, traffic closes in from behind as the ego reaches the merge section
    TRAFFIC_OVERRIDES = {"ACC_MAX": 3.0}  # m/s^2, followers cannot brake hard for a car that cuts in
    MIN_GAP = 15.0  # m, centre to centre: about two car lengths of gap
    MERGE_WINDOW = (270.0, MERGE_END)  # m, the last 40 m before the barrier
