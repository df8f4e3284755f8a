"""The paper's action: MultiDiscrete([5, 5, 3]) = waypoint, reference speed, lane change.

Decoding: the lane change picks the reference path (relative to the one being tracked, only
towards an adjacent path within reach); the waypoint is one of the 5 nearest waypoints ahead of
the ego on that path (spaced `waypoint_spacing`); the speed is {0, 1/4, 1/2, 3/4, 1} x v_limit.
"""

from __future__ import annotations

import numpy as np
from gymnasium import spaces
from highway_env.envs.common.action import ActionType

from learningflow.sim.envs.ego import Decision, EgoVehicle

N_WAYPOINTS = 5
SPEED_FRACTIONS = (0.0, 0.25, 0.5, 0.75, 1.0)
LANE_CHANGES = (-1, 0, 1)  # left (towards lane 0), keep, right


class PaperAction(ActionType):
    """Decode one MultiDiscrete action into a `Decision` for the ego vehicle."""

    def space(self) -> spaces.MultiDiscrete:
        return spaces.MultiDiscrete([N_WAYPOINTS, len(SPEED_FRACTIONS), len(LANE_CHANGES)])

    @property
    def vehicle_class(self) -> type:
        return EgoVehicle

    def decode(self, action) -> Decision:
        """The decision an action stands for, from the ego's current state."""
        wp, sp, lc = (int(a) for a in np.asarray(action).ravel()[:3])
        env, ego = self.env, self.controlled_vehicle
        path_id = env.lane_change_target(ego.decision.path_id, LANE_CHANGES[lc])
        spacing = env.cfg.waypoint_spacing
        s_ego, _ = env.paths[path_id].local_coordinates(ego.position)
        # Waypoints sit at multiples of the spacing; the first is the next one strictly ahead.
        waypoint_s = (np.floor(s_ego / spacing) + 1 + wp) * spacing
        return Decision(path_id, float(waypoint_s), SPEED_FRACTIONS[sp] * env.cfg.speed_limit)

    def act(self, action) -> None:
        self.last_decision = self.decode(action)
        self.controlled_vehicle.decide(self.last_decision)

    def get_available_actions(self):
        raise NotImplementedError("MultiDiscrete action: every combination is available")
