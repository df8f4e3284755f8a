"""Scenario registry and the one call the trainer and the worker use: `make_env`.

The scenarios themselves live in `learningflow.sim.envs` (highway-env subclasses registered as
gymnasium ids `learningflow/<name>-v0`); this module names them, describes them in words for
the agents' prompts, and builds them with a reward program and a curriculum cell.
"""

from __future__ import annotations

from dataclasses import dataclass

import gymnasium as gym
import numpy as np

from learningflow.sim.curriculum import VEHICLE_COUNTS, CurriculumCell, describe_curriculum_set
from learningflow.sim.envs import ENV_CLASSES, ENV_IDS
from learningflow.sim.envs.base import default_reward_source
from learningflow.sim.reward_state import RewardFn, RewardState


def _steps(name: str) -> int:
    """The env's step budget (policy steps of 1 s before a timeout): the env class owns it, the spec repeats none."""
    return ENV_CLASSES[name].CONFIG_DEFAULTS["max_steps"]


def _traffic_speed(name: str) -> str:
    """The env's traffic speed range in words, e.g. '40-70% of the limit'."""
    low, high = ENV_CLASSES[name].TRAFFIC_SPEED
    return f"{100 * low:g}-{100 * high:g}% of the limit"


_COMMON = (
    " Each decision (once per second) picks one of the 5 nearest waypoints ahead on the "
    "reference path, a reference speed of 0, 1/4, 1/2, 3/4 or 1 times the speed limit, and a "
    "lane change (left, keep, right); a model predictive controller tracks it. The episode "
    "ends in success (target reached), collision (also leaving the road) or timeout."
)


@dataclass(frozen=True)
class ScenarioSpec:
    """What the rest of the system needs to know about one scenario."""

    name: str
    description: str  # context descriptor shown to the agents
    vehicle_counts: dict[str, int]  # surrounding vehicles per density
    max_steps: int  # policy steps before a timeout
    route_length: float  # m, longest distance from a start position to the target
    env_id: str  # gymnasium id
    reward: str = ""  # whose manual reward it uses ("": its own)


SCENARIOS: dict[str, ScenarioSpec] = {
    "merging": ScenarioSpec(
        name="merging",
        description=(
            "On-ramp merging: the ego vehicle starts at a random position on an on-ramp that "
            "becomes a short merge lane ending at a barrier; it must change into the main-road "
            "lane nearest the ramp (lane 1 of two) and drive past the end of the merge section, "
            "about 300 m ahead, without colliding. Speed limit 25 m/s. Surrounding vehicles "
            "drive on the two main lanes with IDM/MOBIL behaviour and do not yield on purpose; "
            "waiting too long forces a stop at the end of the merge lane." + _COMMON
        ),
        vehicle_counts=VEHICLE_COUNTS["merging"],
        max_steps=_steps("merging"),
        route_length=350.0,
        env_id=ENV_IDS["merging"],
    ),
    "overtaking": ScenarioSpec(
        name="overtaking",
        description=(
            "Multi-lane overtaking: the ego vehicle starts in the middle lane of a straight "
            "three-lane road and must reach the end of the road section, about 380 m ahead, "
            "without colliding. Speed limit 25 m/s. The surrounding vehicles drive ahead of the "
            f"ego at {_traffic_speed('overtaking')} (the first one in the ego lane) with IDM/MOBIL "
            "behaviour, so the ego has to change lanes to pass them." + _COMMON
        ),
        vehicle_counts=VEHICLE_COUNTS["overtaking"],
        max_steps=_steps("overtaking"),
        route_length=390.0,
        env_id=ENV_IDS["overtaking"],
    ),
}


_MERGING_HARD = ENV_CLASSES["merging_hard"]  # the description's numbers are the env's own
_MERGE_LENGTH = _MERGING_HARD.MERGE_WINDOW[1] - _MERGING_HARD.MERGE_WINDOW[0]  # m, ends at the barrier
SCENARIOS["merging_hard"] = ScenarioSpec(
    name="merging_hard",
    description=SCENARIOS["merging"].description.replace(
        "Surrounding vehicles drive on the two main lanes",
        f"The ego may merge only on the last {_MERGE_LENGTH:g} m before the barrier and has {_steps('merging_hard')} s "
        "to reach the target. "
        "Surrounding vehicles drive close together, closing in from behind the ego, on the two main lanes; "
        f"they brake at most {_MERGING_HARD.TRAFFIC_OVERRIDES['ACC_MAX']:g} m/s^2 for a car that cuts in, and drive",
    ),
    vehicle_counts=VEHICLE_COUNTS["merging_hard"],
    max_steps=_steps("merging_hard"),
    route_length=SCENARIOS["merging"].route_length,
    env_id=ENV_IDS["merging_hard"],
    reward="merging",
)
SCENARIOS["overtaking_hard"] = ScenarioSpec(
    name="overtaking_hard",
    description=SCENARIOS["overtaking"].description.replace(
        _traffic_speed("overtaking"), _traffic_speed("overtaking_hard")
    ),
    vehicle_counts=VEHICLE_COUNTS["overtaking_hard"],
    max_steps=_steps("overtaking_hard"),
    route_length=SCENARIOS["overtaking"].route_length,
    env_id=ENV_IDS["overtaking_hard"],
    reward="overtaking",
)
PAPER_SCENARIOS: tuple[str, ...] = ("merging", "overtaking")  # the defaults; the *_hard settings are opt-in


def get_scenario(name: str) -> ScenarioSpec:
    """Look a scenario up; the error lists the valid names."""
    try:
        return SCENARIOS[name]
    except KeyError:
        raise ValueError(f"unknown scenario {name!r}; valid scenarios: {', '.join(SCENARIOS)}") from None


def scenario_description(name: str) -> str:
    """The task and its curriculum set in words (the agents' context descriptor)."""
    return get_scenario(name).description + "\n\n" + describe_curriculum_set(name)


def default_reward_code(name: str) -> str:
    """The hand-written manual reward of a scenario, as Python source."""
    spec = get_scenario(name)
    return default_reward_source(spec.reward or name)


def make_env(
    scenario: str,
    *,
    cell: CurriculumCell | str | None = None,
    reward_fn: RewardFn | None = None,
    seed: int | None = None,
    config: dict | None = None,
) -> gym.Env:
    """Build one scenario env with a reward program (None: the manual reward) and a cell.

    `config` overrides `ScenarioConfig` fields (unknown keys fail with the valid ones listed);
    `env.reset(options={"cell": ...})` switches the cell without rebuilding.
    """
    spec = get_scenario(scenario)
    env = gym.make(spec.env_id, config=config, cell=cell, reward_fn=reward_fn)
    if seed is not None:
        env.reset(seed=seed)
        env.action_space.seed(seed)
    return env


def make_unwrapped(scenario: str, **kwargs):
    """The bare highway-env subclass (no gymnasium wrappers), e.g. for benchmarks."""
    get_scenario(scenario)
    return ENV_CLASSES[scenario](**kwargs)


def record_states(scenario: str, n: int, seed: int) -> list[RewardState]:
    """Drive the scenario with random actions and keep the reward states (for dry runs)."""
    captured: list[RewardState] = []

    def capture(state: RewardState) -> tuple[float, dict[str, float]]:
        captured.append(state)
        return 0.0, {}

    rng = np.random.default_rng(seed)
    cells = [CurriculumCell(density=d, motion="random") for d in get_scenario(scenario).vehicle_counts]
    env = make_env(scenario, reward_fn=capture)
    nvec = env.action_space.nvec
    episode = 0
    while len(captured) < n:
        env.reset(seed=seed + episode, options={"cell": cells[episode % len(cells)]})
        done = False
        while not done and len(captured) < n:
            _, _, terminated, truncated, _ = env.step(rng.integers(nvec))
            done = terminated or truncated
        episode += 1
    env.close()
    return captured
