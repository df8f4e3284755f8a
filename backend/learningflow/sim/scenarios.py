"""Scenario registry and the env wrapper that plugs a reward program and a curriculum cell in.

First version on highway-env's stock merge road; the paper-faithful scenarios replace the
internals behind the same `make_env` call.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym
import numpy as np
from highway_env.envs.merge_env import MergeEnv

from learningflow.sim.curriculum import DRIVING_STYLES, MOTION_MODES, CurriculumCell
from learningflow.sim.reward_state import RewardState

RewardFn = Callable[[RewardState], tuple[float, dict[str, float]]]
DEFAULT_REWARDS_DIR = Path(__file__).with_name("default_rewards")


@dataclass(frozen=True)
class ScenarioSpec:
    """What the rest of the system needs to know about one scenario."""

    name: str
    description: str  # context descriptor shown to the agents
    vehicle_counts: dict[str, int]  # surrounding vehicles per density
    max_steps: int  # policy steps before a timeout
    route_length: float  # m, longest distance from a start position to the target


SCENARIOS: dict[str, ScenarioSpec] = {
    "merging": ScenarioSpec(
        name="merging",
        description=(
            "On-ramp merging: the ego vehicle starts on an on-ramp that ends at a barrier and "
            "must merge into the two-lane main road and reach the end of the merge section "
            "without colliding. Surrounding vehicles drive on the main road with IDM/MOBIL "
            "behaviour; the ramp is short, so waiting too long forces a stop at its end."
        ),
        vehicle_counts={"empty": 0, "low": 2, "medium": 4, "high": 8},
        max_steps=30,
        route_length=320.0,
    ),
}


def get_scenario(name: str) -> ScenarioSpec:
    """Look a scenario up; the error lists the valid names."""
    try:
        return SCENARIOS[name]
    except KeyError:
        raise ValueError(f"unknown scenario {name!r}; valid scenarios: {', '.join(SCENARIOS)}") from None


def scenario_description(name: str) -> str:
    return get_scenario(name).description


def default_reward_code(name: str) -> str:
    """The hand-written manual reward of a scenario, as Python source."""
    get_scenario(name)
    return (DEFAULT_REWARDS_DIR / f"{name}.py").read_text()


class MergingEnv(MergeEnv):
    """Stock merge road with the ego on the ramp and a curriculum cell deciding the traffic."""

    GOAL_X = 370.0  # m, end of the merge section on the main road

    cell: CurriculumCell = CurriculumCell()

    def _make_vehicles(self) -> None:
        road = self.road
        ramp = road.network.get_lane(("j", "k", 0))
        ego = self.action_type.vehicle_class(road, ramp.position(self.np_random.uniform(60.0, 110.0), 0.0), speed=20.0)
        road.vehicles.append(ego)
        other_type = self.config_vehicle_type()
        count = SCENARIOS["merging"].vehicle_counts[self.cell.density]
        slots = np.sort(self.np_random.choice(np.arange(10, 250, 12.0), size=count, replace=False))
        for x in slots:
            lane = road.network.get_lane(("a", "b", int(self.np_random.integers(2))))
            vehicle = other_type(road, lane.position(float(x), 0.0), speed=float(self.np_random.uniform(22, 28)))
            _apply_style(vehicle, self._style_name())
            road.vehicles.append(vehicle)
        self.vehicle = ego

    def config_vehicle_type(self):
        from highway_env import utils

        return utils.class_from_path(self.config["other_vehicles_type"])

    def _style_name(self) -> str:
        if self.cell.motion == "random":
            return str(self.np_random.choice([m for m in MOTION_MODES if m != "random"]))
        return self.cell.motion

    def _is_terminated(self) -> bool:
        return self.vehicle.crashed or not self.vehicle.on_road or self.vehicle.position[0] > self.GOAL_X


def _apply_style(vehicle, style: str) -> None:
    """Set IDM/MOBIL parameters of one surrounding vehicle (instance attributes override the class)."""
    s = DRIVING_STYLES[style]
    vehicle.TIME_WANTED = s.time_wanted
    vehicle.DISTANCE_WANTED = s.distance_wanted
    vehicle.ACC_MAX = s.acc_max
    vehicle.COMFORT_ACC_MIN = s.comfort_acc_min
    vehicle.POLITENESS = s.politeness
    vehicle.LANE_CHANGE_MIN_ACC_GAIN = s.lane_change_min_acc_gain
    vehicle.style = style


class ScenarioEnv(gym.Wrapper):
    """Computes the RewardState each step, calls the reward program, decides the outcome."""

    def __init__(self, env: MergingEnv, spec: ScenarioSpec, reward_fn: RewardFn, cell: CurriculumCell):
        super().__init__(env)
        self.spec_ = spec
        self.reward_fn = reward_fn
        self.cell = cell
        self._steps = 0
        self._prev_x = 0.0
        self._prev_lane = 0

    def set_reward_fn(self, reward_fn: RewardFn) -> None:
        self.reward_fn = reward_fn

    def reset(self, *, seed=None, options=None):
        if options and "cell" in options:
            self.cell = options["cell"]
        self.env.unwrapped.cell = self.cell
        obs, info = self.env.reset(seed=seed)
        vehicle = self.env.unwrapped.vehicle
        self._steps = 0
        self._prev_x = float(vehicle.position[0])
        self._prev_lane = int(vehicle.lane_index[2])
        info["cell"] = self.cell.key
        return obs, info

    def step(self, action):
        obs, _, terminated, truncated, info = self.env.step(action)
        self._steps += 1
        base = self.env.unwrapped
        vehicle = base.vehicle
        collided = bool(vehicle.crashed or not vehicle.on_road)
        success = not collided and float(vehicle.position[0]) > base.GOAL_X
        timeout = not (collided or success) and self._steps >= self.spec_.max_steps
        state = self._state(base, collided, success, timeout)
        total, components = self.reward_fn(state)
        done = collided or success or timeout
        info = {"reward_components": components, "cell": self.cell.key}
        if done:
            info["outcome"] = "collision" if collided else "success" if success else "timeout"
        return obs, float(total), bool(collided or success), bool(timeout and not (collided or success)), info

    def _state(self, base: MergingEnv, collided: bool, success: bool, timeout: bool) -> RewardState:
        vehicle = base.vehicle
        road = base.road
        x = float(vehicle.position[0])
        lane_id = vehicle.lane_index
        lane = road.network.get_lane(lane_id)
        longitudinal, _ = lane.local_coordinates(vehicle.position)
        front, rear = road.neighbour_vehicles(vehicle, lane_id)
        front_gap = _gap(vehicle, front)
        rear_gap = _gap(rear, vehicle) if rear is not None else math.inf
        others = [v for v in road.vehicles if v is not vehicle]
        nearest = min((float(np.linalg.norm(v.position - vehicle.position)) for v in others), default=math.inf)
        lane_int = int(lane_id[2])
        speed = float(vehicle.speed)
        state = RewardState(
            speed=speed,
            speed_limit=30.0,
            heading_error=float(vehicle.heading - lane.heading_at(longitudinal)),
            distance_to_goal=max(0.0, base.GOAL_X - x),
            progress=x - self._prev_x,
            lane_index=lane_int,
            on_target_lane=lane_id[:2] not in {("j", "k"), ("k", "b")} and lane_int in (0, 1),
            lane_changed=lane_int != self._prev_lane,
            front_gap=front_gap,
            rear_gap=rear_gap,
            time_headway=front_gap / speed if speed > 0.1 and math.isfinite(front_gap) else math.inf,
            nearest_distance=nearest,
            n_vehicles=len(others),
            step=self._steps - 1,
            max_steps=self.spec_.max_steps,
            collided=collided,
            success=success,
            timeout=timeout,
            density=self.cell.density,
            motion=self.cell.motion,
        )
        self._prev_x = x
        self._prev_lane = lane_int
        return state


def _gap(rear, front) -> float:
    """Bumper-to-bumper distance from `rear` to `front` (inf when one is missing)."""
    if rear is None or front is None:
        return math.inf
    return float(np.linalg.norm(front.position - rear.position) - (front.LENGTH + rear.LENGTH) / 2)


def make_env(
    scenario: str, *, cell: CurriculumCell | None = None, reward_fn: RewardFn | None = None, seed: int | None = None
) -> gym.Env:
    """Build one scenario env with a reward program (default: the manual reward) and a cell."""
    spec = get_scenario(scenario)
    if reward_fn is None:
        from learningflow.agents.sandbox import compile_reward

        reward_fn = compile_reward(default_reward_code(scenario))
    base = MergingEnv(config={"duration": spec.max_steps})
    env = ScenarioEnv(base, spec, reward_fn, cell or CurriculumCell())
    if seed is not None:
        env.reset(seed=seed)
        env.action_space.seed(seed)
    return env


def record_states(scenario: str, n: int, seed: int) -> list[RewardState]:
    """Drive the scenario with random actions and keep the reward states (for dry runs)."""
    captured: list[RewardState] = []

    def capture(state: RewardState) -> tuple[float, dict[str, float]]:
        captured.append(state)
        return 0.0, {}

    rng = np.random.default_rng(seed)
    cells = [CurriculumCell(density=d, motion="random") for d in SCENARIOS[scenario].vehicle_counts]
    env = make_env(scenario, reward_fn=capture)
    episode = 0
    while len(captured) < n:
        env.reset(seed=seed + episode, options={"cell": cells[episode % len(cells)]})
        done = False
        while not done and len(captured) < n:
            _, _, terminated, truncated, _ = env.step(int(rng.integers(env.action_space.n)))
            done = terminated or truncated
        episode += 1
    env.close()
    return captured
