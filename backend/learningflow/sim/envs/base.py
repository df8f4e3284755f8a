"""Common base of the paper scenarios: spaces, decision tracking, outcomes, reward plug point.

A subclass builds the road (`_make_road`: sets `paths`, `destination`, `route_length`), places
the vehicles (`_make_vehicles`: ego + traffic for `self.cell`) and says when the goal is reached.
Each policy step the env computes a `RewardState`, calls the reward program and reports exactly
one outcome at the end of an episode (collision, also off road > success > timeout).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from highway_env.envs.common.abstract import AbstractEnv
from highway_env.road.road import Road
from highway_env.vehicle.behavior import IDMVehicle

from learningflow.sim.curriculum import VEHICLE_COUNTS, CurriculumCell
from learningflow.sim.envs.action import LANE_CHANGES, PaperAction
from learningflow.sim.envs.config import ScenarioConfig, mpc_config_for, validate_config
from learningflow.sim.envs.ego import EgoVehicle
from learningflow.sim.envs.fastidm import FastIDMVehicle
from learningflow.sim.envs.fastroad import FastRoad
from learningflow.sim.envs.observation import PaperObservation
from learningflow.sim.envs.path import LanePath
from learningflow.sim.mpc.controller import MPCController
from learningflow.sim.reward_state import RewardFn, RewardState

DEFAULT_REWARDS_DIR = Path(__file__).resolve().parent.parent / "default_rewards"


def default_reward_source(scenario: str) -> str:
    return (DEFAULT_REWARDS_DIR / f"{scenario}.py").read_text()


def load_default_reward(scenario: str) -> RewardFn:
    """The hand-written manual reward of a scenario (our own trusted source, no sandbox)."""
    namespace: dict = {}
    path = DEFAULT_REWARDS_DIR / f"{scenario}.py"
    exec(compile(path.read_text(), str(path), "exec"), namespace)  # noqa: S102
    return namespace["reward"]


def as_cell(cell: CurriculumCell | str | None) -> CurriculumCell:
    if cell is None:
        return CurriculumCell()
    return cell if isinstance(cell, CurriculumCell) else CurriculumCell.parse_key(cell)


class LearningFlowEnv(AbstractEnv):
    """highway-env env with the paper's observation, action, MPC executor and outcomes."""

    SCENARIO = ""
    REWARD = ""  # the manual reward's file (default_rewards/<REWARD>.py); "": the scenario's own
    CONFIG_DEFAULTS: dict = {}
    TRAFFIC_OVERRIDES: dict = {}  # IDM/MOBIL attributes set on every surrounding vehicle after its style
    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 2}

    paths: dict[int, LanePath]
    destination: tuple[float, float, float]  # x m, y m, heading rad
    route_length: float  # m, scale of the destination row of the observation
    start_path: int

    def __init__(
        self,
        config: dict | None = None,
        render_mode: str | None = None,
        *,
        cell: CurriculumCell | str | None = None,
        reward_fn: RewardFn | None = None,
    ):
        self.cfg: ScenarioConfig = validate_config(ScenarioConfig, config, self.CONFIG_DEFAULTS)
        self.cell = as_cell(cell)
        self.reward_fn = reward_fn or load_default_reward(self.REWARD or self.SCENARIO)
        self.controller = MPCController(mpc_config_for(self.cfg)) if self.cfg.low_level == "mpc" else None
        self._episode_steps = 0
        super().__init__(
            config={
                "simulation_frequency": self.cfg.simulation_frequency,
                "policy_frequency": self.cfg.policy_frequency,
            },
            render_mode=render_mode,
        )

    # ----- configuration -------------------------------------------------------------------
    @property
    def traffic_class(self) -> type:
        """IDM class of the surrounding vehicles: the fast twin unless fast_road is off."""
        return FastIDMVehicle if self.cfg.fast_road else IDMVehicle

    @property
    def road_class(self) -> type:
        """Road class: the batched twin unless fast_road is off."""
        return FastRoad if self.cfg.fast_road else Road

    @property
    def vehicle_count(self) -> int:
        return VEHICLE_COUNTS[self.SCENARIO][self.cell.density]

    def set_reward_fn(self, reward_fn: RewardFn) -> None:
        self.reward_fn = reward_fn

    def define_spaces(self) -> None:
        """Spaces are fixed by the config: build them once, keep them across resets."""
        if self.action_type is None:
            self.observation_type = PaperObservation(self)
            self.action_type = PaperAction(self)
            self.observation_space = self.observation_type.space()
            self.action_space = self.action_type.space()

    # ----- scene -----------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        options = dict(options or {})
        if "cell" in options:
            self.cell = as_cell(options.pop("cell"))
        if options:
            raise ValueError(f"unknown reset option(s) {sorted(options)}; valid options: cell")
        obs, _ = super().reset(seed=seed)
        return obs, {"cell": self.cell.key}

    def _reset(self) -> None:
        self._make_road()
        self._make_vehicles()
        ego = self.vehicle
        assert isinstance(ego, EgoVehicle)
        ego.configure(
            paths=self.paths,
            path_id=self.start_path,
            controller=self.controller,
            comfort_acc=self.cfg.comfort_acc,
            hold=self.cfg.mpc_substeps,
        )
        self._episode_steps = 0
        self._episode_fallbacks = 0
        self._prev_x = float(ego.position[0])
        self._prev_path = self.start_path

    def _make_road(self) -> None:
        raise NotImplementedError

    def _make_vehicles(self) -> None:
        raise NotImplementedError

    def _goal_reached(self) -> bool:
        return bool(self.vehicle.position[0] >= self.destination[0])

    def lane_change_allowed(self, from_path: int, to_path: int) -> bool:
        """Scenario hook: may the ego switch from one path to the other here?"""
        return True

    def lane_change_target(self, path_id: int, change: int) -> int:
        """Path after a lane change request: adjacent, existing and within reach, else unchanged."""
        target = path_id + change
        if change == 0 or target not in self.paths:
            return path_id
        _, r = self.paths[target].local_coordinates(self.vehicle.position)
        # Reachable: at most 1.5 lane widths away laterally (adjacent lane), as highway-env's
        # `is_reachable_from`, and allowed by the scenario (e.g. not across the ramp barrier).
        if abs(r) > 1.5 * self.paths[target].width or not self.lane_change_allowed(path_id, target):
            return path_id
        return target

    def current_path(self) -> tuple[int, float]:
        """Path the ego is physically closest to, and its lateral offset from its centre."""
        best = min(
            ((abs(r), k, r) for k, p in self.paths.items() for r in [p.local_coordinates(self.vehicle.position)[1]])
        )
        return best[1], float(best[2])

    # ----- step ------------------------------------------------------------------------------
    def step(self, action):
        action = np.asarray(action)
        if action.shape != (3,) or not self.action_space.contains(action.astype(np.int64)):
            raise ValueError(f"action must be 3 integers in [0,5) x [0,5) x [0,3), got {action}")
        fallbacks_before = self.controller.stats.fallbacks if self.controller else 0
        self.time += 1 / self.config["policy_frequency"]
        self._simulate(action.astype(np.int64))
        self._episode_steps += 1
        fallbacks = (self.controller.stats.fallbacks if self.controller else 0) - fallbacks_before
        self._episode_fallbacks += fallbacks
        obs = self.observation_type.observe()

        collided, success, timeout = self._outcome_flags()
        state = self._reward_state(action, collided, success, timeout, fallbacks)
        total, components = self.reward_fn(state)
        info = {
            "reward_components": {k: float(v) for k, v in components.items()},
            "cell": self.cell.key,
            "speed": float(self.vehicle.speed),
            "crashed": bool(self.vehicle.crashed),
            "mpc_fallbacks": fallbacks,
            "mpc_fallbacks_episode": self._episode_fallbacks,
        }
        if collided or success or timeout:
            info["outcome"] = "collision" if collided else "success" if success else "timeout"
        return obs, float(total), bool(collided or success), bool(timeout), info

    def _outcome_flags(self) -> tuple[bool, bool, bool]:
        """Exactly one of them is true at the end of an episode: collision > success > timeout."""
        ego = self.vehicle
        collided = bool(ego.crashed or not ego.on_road)  # off road counts as a collision
        success = not collided and self._goal_reached()
        timeout = not (collided or success) and self._episode_steps >= self.cfg.max_steps
        return collided, success, timeout

    def _is_terminated(self) -> bool:
        collided, success, _ = self._outcome_flags()
        return collided or success

    def _is_truncated(self) -> bool:
        return self._outcome_flags()[2]

    def _reward(self, action) -> float:  # highway-env API; the reward comes from step()
        return 0.0

    def _rewards(self, action) -> dict[str, float]:  # highway-env API, unused
        return {}

    def _info(self, obs, action=None) -> dict:  # highway-env API; step() builds the info
        return {}

    def _reward_state(self, action, collided: bool, success: bool, timeout: bool, fallbacks: int) -> RewardState:
        ego, road = self.vehicle, self.road
        x = float(ego.position[0])
        path_id, lateral = self.current_path()
        lane = road.network.get_lane(ego.lane_index)
        s_lane, _ = lane.local_coordinates(ego.position)
        front, rear = road.neighbour_vehicles(ego, ego.lane_index)
        front_gap, rear_gap = _gap(ego, front), _gap(rear, ego)
        others = [v for v in road.vehicles if v is not ego]
        nearest = min((float(np.linalg.norm(v.position - ego.position)) for v in others), default=math.inf)
        speed = float(ego.speed)
        decision = ego.decision
        s_path, _ = self.paths[decision.path_id].local_coordinates(ego.position)
        state = RewardState(
            speed=speed,
            speed_limit=self.cfg.speed_limit,
            heading_error=float((ego.heading - lane.heading_at(s_lane) + np.pi) % (2 * np.pi) - np.pi),
            distance_to_goal=max(0.0, float(self.destination[0]) - x),
            progress=x - self._prev_x,
            lane_index=path_id,
            on_target_lane=self.on_target_lane(path_id),
            lane_changed=path_id != self._prev_path,
            front_gap=front_gap,
            rear_gap=rear_gap,
            time_headway=front_gap / speed if speed > 0.1 and math.isfinite(front_gap) else math.inf,
            nearest_distance=nearest,
            n_vehicles=len(others),
            step=self._episode_steps - 1,
            max_steps=self.cfg.max_steps,
            collided=collided,
            success=success,
            timeout=timeout,
            density=self.cell.density,
            motion=self.cell.motion,
            lateral_offset=lateral,
            acceleration=float(ego.action.get("acceleration", 0.0)),
            steering=float(ego.action.get("steering", 0.0)),
            target_speed=float(decision.v_ref),
            waypoint_distance=float(decision.waypoint_s - s_path),
            lane_change_requested=LANE_CHANGES[int(action[2])],
            mpc_fallbacks=fallbacks,
        )
        self._prev_x, self._prev_path = x, path_id
        return state

    def on_target_lane(self, path_id: int) -> bool:
        return True


def _gap(rear, front) -> float:
    """Bumper-to-bumper distance from `rear` to `front` (inf when one is missing)."""
    if rear is None or front is None:
        return math.inf
    return float(np.linalg.norm(front.position - rear.position) - (front.LENGTH + rear.LENGTH) / 2)
