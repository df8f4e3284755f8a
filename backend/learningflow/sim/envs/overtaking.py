"""Multi-lane overtaking (paper IV-A): ego in the middle lane behind slower traffic.

Road: a straight three-lane highway-env road. Traffic: 0/1/2/3 slower IDM vehicles ahead of the
ego, the first one in the ego lane. Success = reaching the end of the road section.
"""

from __future__ import annotations

from highway_env.road.road import RoadNetwork

from learningflow.sim.envs.base import LearningFlowEnv
from learningflow.sim.envs.ego import EgoVehicle
from learningflow.sim.envs.path import LanePath
from learningflow.sim.envs.traffic import sample_positions, spawn, style_for


class OvertakingEnv(LearningFlowEnv):
    """Ego starts in the middle lane; slower vehicles ahead must be overtaken."""

    SCENARIO = "overtaking"
    CONFIG_DEFAULTS = {"max_steps": 40, "speed_limit": 25.0}
    LANES = 3
    ROAD_LENGTH = 500.0  # m
    GOAL_X = 400.0  # m, end of the road section (target)
    EGO_LANE = 1  # middle lane
    EGO_START_X = (10.0, 30.0)  # m
    EGO_START_SPEED = (15.0, 22.0)  # m/s
    AHEAD = (30.0, 150.0)  # m, traffic placed this far ahead of the ego
    TRAFFIC_SPEED = (0.4, 0.7)  # x v_limit: slower than the ego may drive
    MIN_GAP = 25.0  # m, between consecutive vehicles of one lane (centre to centre)

    def _make_road(self) -> None:
        net = RoadNetwork.straight_road_network(self.LANES, length=self.ROAD_LENGTH, speed_limit=self.cfg.speed_limit)
        history = self.config["show_trajectories"]
        self.road = self.road_class(network=net, np_random=self.np_random, record_history=history)
        self.paths = {i: LanePath([net.get_lane(("0", "1", i))], [("0", "1", i)]) for i in range(self.LANES)}
        y = float(self.paths[self.EGO_LANE].position(self.GOAL_X, 0.0)[1])
        self.destination = (self.GOAL_X, y, 0.0)
        self.route_length = self.GOAL_X
        self.start_path = self.EGO_LANE

    def _make_vehicles(self) -> None:
        rng, road = self.np_random, self.road
        lane = road.network.get_lane(("0", "1", self.EGO_LANE))
        x0 = float(rng.uniform(*self.EGO_START_X))
        ego = EgoVehicle(
            road,
            lane.position(x0, 0.0),
            lane.heading_at(x0),
            float(rng.uniform(*self.EGO_START_SPEED)),
            target_lane_index=("0", "1", self.EGO_LANE),
        )
        road.vehicles.append(ego)
        self.vehicle = ego
        n = self.vehicle_count
        # The first vehicle blocks the ego lane; the others take random lanes.
        lanes = [self.EGO_LANE] * min(n, 1) + [int(rng.integers(self.LANES)) for _ in range(n - 1)]
        lo, hi = (x0 + d for d in self.AHEAD)
        for lane_id in range(self.LANES):
            count = lanes.count(lane_id)
            for x in sample_positions(rng, count, lo, hi, self.MIN_GAP):
                speed = float(rng.uniform(*self.TRAFFIC_SPEED)) * self.cfg.speed_limit
                spawn(
                    road,
                    road.network.get_lane(("0", "1", lane_id)),
                    float(x),
                    speed,
                    style_for(self.cell, rng),
                    self.traffic_class,
                    self.TRAFFIC_OVERRIDES,
                )


class OvertakingHardEnv(OvertakingEnv):
    """Overtaking with more vehicles ahead (`VEHICLE_COUNTS`), closer together and slower (`TRAFFIC_SPEED`), so
    following the slowest does not finish the route in time and passing needs gaps in busier lanes. Calibrated
    (attempt 3, docs/results.md) so that vanilla PPO lands near the paper's vanilla row. Same road, ego, reward and
    success as `overtaking`."""

    SCENARIO = "overtaking_hard"
    REWARD = "overtaking"
    AHEAD = (25.0, 140.0)  # m
    TRAFFIC_SPEED = (0.35, 0.55)  # x v_limit; following a car at 35% (8.75 m/s) takes 43 s for 380 m: > 40 s
    MIN_GAP = 20.0  # m
