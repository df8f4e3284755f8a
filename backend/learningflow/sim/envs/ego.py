"""The ego vehicle: holds the policy's decoded decision and turns it into controls per sub-step.

Subclasses highway-env's `ControlledVehicle`, so the plant is highway-env's bicycle model. Every
simulation sub-step `act()` re-solves the MPC from the current state (holding one control over a
policy period spins the car); with `low_level="highway"` highway-env's own P controllers track
the same decision instead (used to measure the MPC overhead).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from highway_env.vehicle.controller import ControlledVehicle

from learningflow.sim.envs.path import LanePath
from learningflow.sim.mpc.controller import MPCController
from learningflow.sim.mpc.reference import lane_reference


@dataclass(frozen=True)
class Decision:
    """A decoded action: follow path `path_id`, reach its centre at `waypoint_s`, at `v_ref`."""

    path_id: int
    waypoint_s: float  # m, arc length of the chosen waypoint on the path
    v_ref: float  # m/s


class EgoVehicle(ControlledVehicle):
    """highway-env vehicle driven by a `Decision` through the MPC (or highway-env's controller)."""

    def configure(
        self,
        *,
        paths: dict[int, LanePath],
        path_id: int,
        controller: MPCController | None,
        comfort_acc: float,
        hold: int = 1,
    ) -> None:
        """Attach the reference paths and the low-level controller (None = highway-env's).

        `hold`: sub-steps per MPC interval; the MPC re-solves every `hold` sub-steps (and on
        every new decision) and its first control is held in between.
        """
        self.paths = paths
        self.hold = hold
        self._since_solve = hold  # solve at the first sub-step
        self.controller = controller
        self.comfort_acc = comfort_acc
        s, _ = paths[path_id].local_coordinates(self.position)
        self.decision = Decision(path_id, s, float(self.speed))
        self.target_speed = float(self.speed)
        if controller is not None:
            controller.reset()

    def decide(self, decision: Decision) -> None:
        """Store a new decision; it is tracked until the next one."""
        self.decision = decision
        self._since_solve = self.hold  # re-solve right away for the new reference
        self.target_speed = decision.v_ref
        path = self.paths[decision.path_id]
        self.target_lane_index = path.lane_index_at(decision.waypoint_s)

    def act(self, action=None) -> None:
        """Compute this sub-step's (acceleration, steering) from the stored decision."""
        if self.crashed:  # the plant overrides the controls of a crashed vehicle anyway
            return
        if self.controller is not None and self._since_solve < self.hold:
            self._since_solve += 1  # zero-order hold of the MPC's first control
            return
        d = self.decision
        path = self.paths[d.path_id]
        s0, r0 = path.local_coordinates(self.position)
        if self.controller is None:
            # highway-env's own cascade of P controllers on the lane under the path at s0.
            lane_index = path.lane_index_at(max(s0, 0.0))
            self.action = {
                "steering": float(
                    np.clip(self.steering_control(lane_index), -self.MAX_STEERING_ANGLE, self.MAX_STEERING_ANGLE)
                ),
                "acceleration": self.speed_control(d.v_ref),
            }
            return
        cfg = self.controller.config
        ref = lane_reference(
            path,
            s0=s0,
            r0=r0,
            speed=self.speed,
            heading=self.heading,
            v_ref=d.v_ref,
            waypoint_s=d.waypoint_s,
            horizon=cfg.horizon,
            dt=cfg.dt,
            comfort_acc=self.comfort_acc,
        )
        state = np.array([self.position[0], self.position[1], self.heading, self.speed])
        cmd = self.controller.step(state, ref)
        self._since_solve = 1
        self.action = {"acceleration": cmd.acceleration, "steering": cmd.steering}
