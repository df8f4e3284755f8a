"""Scenarios: outcomes, spawning per cell, reproducibility, spaces, config errors."""

from __future__ import annotations

import itertools

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from learningflow.sim.curriculum import DRIVING_STYLES, VEHICLE_COUNTS, CurriculumCell, all_cells
from learningflow.sim.envs import ENV_IDS
from learningflow.sim.envs.traffic import STYLES, sample_positions
from learningflow.sim.reward_state import RewardState
from learningflow.sim.scenarios import (
    SCENARIOS,
    default_reward_code,
    get_scenario,
    make_env,
    make_unwrapped,
    record_states,
    scenario_description,
)
from stable_baselines3.common.env_checker import check_env as sb3_check_env

from tests.sim.helpers import cruise, merge, run_episode, stand

SCRIPTED = {"overtaking": cruise, "merging": merge}


@pytest.fixture(scope="module", params=["overtaking", "merging"])
def scenario(request):
    return request.param


@pytest.mark.parametrize("low_level", ["mpc", "highway"])
def test_scripted_policy_succeeds_in_the_empty_cell(scenario, low_level):
    env = make_env(scenario, cell="empty/normal", config={"low_level": low_level})
    for seed in range(2):
        infos, _ = run_episode(env, SCRIPTED[scenario], seed)
        assert infos[-1]["outcome"] == "success"
        assert all("outcome" not in i for i in infos[:-1])  # exactly one outcome, at the end
        assert infos[-1]["mpc_fallbacks_episode"] == 0
        assert infos[-1]["reward_components"]["success"] > 0


def test_driving_into_a_vehicle_is_a_collision():
    # low density overtaking: one slow vehicle ahead in the ego lane; cruise straight into it.
    env = make_env("overtaking", cell="low/aggressive")  # politeness 0: it never yields
    for seed in range(3):
        infos, _ = run_episode(env, cruise, seed)
        assert infos[-1]["outcome"] == "collision"
        assert infos[-1]["reward_components"]["collision"] < 0


def test_leaving_the_road_is_a_collision():
    env = make_env("overtaking", cell="empty/normal")
    env.reset(seed=0)
    info = {}
    for _ in range(3):  # the third lane change would leave the three-lane road: refused
        _, _, term, trunc, info = env.step([0, 4, 2])
    assert not (term or trunc) or info["outcome"] != "collision"
    # Forcing the decision off the road (past the last lane) ends in a collision.
    ego = env.unwrapped.vehicle
    ego.position[1] += 12.0
    _, _, term, _, info = env.step([4, 4, 1])
    assert term and info["outcome"] == "collision"


def test_standing_still_is_a_timeout(scenario):
    env = make_env(scenario, cell="empty/normal")
    infos, _ = run_episode(env, stand, 0)
    assert infos[-1]["outcome"] == "timeout"
    assert len(infos) == get_scenario(scenario).max_steps
    assert env.unwrapped.vehicle.speed < 0.5


def test_every_cell_spawns_the_right_vehicles(scenario):
    env = make_unwrapped(scenario)
    for cell, seed in itertools.product(all_cells(), range(2)):
        env.reset(seed=seed, options={"cell": cell})
        ego, others = env.vehicle, [v for v in env.road.vehicles if v is not env.vehicle]
        assert len(others) == VEHICLE_COUNTS[scenario][cell.density]
        for v in others:
            expected = STYLES if cell.motion == "random" else (cell.motion,)
            assert v.style in expected
            style = DRIVING_STYLES[v.style]
            assert (v.TIME_WANTED, v.POLITENESS) == (style.time_wanted, style.politeness)
            assert 0 < v.speed <= env.cfg.speed_limit
            if scenario == "merging":  # on the two main lanes nearest the ramp
                assert v.lane_index[:2] in {("a", "b"), ("b", "c")} and v.lane_index[2] in (0, 1)
            else:  # all ahead of the ego vehicle
                assert v.position[0] > ego.position[0] + 25
        if scenario == "overtaking" and others:  # at least one blocks the ego lane
            assert any(v.lane_index == ego.lane_index for v in others)
        # Legal: no two vehicles overlap and nothing is crashed at the start.
        everyone = env.road.vehicles
        for a, b in itertools.combinations(everyone, 2):
            dx, dy = np.abs(a.position - b.position)
            assert dy > 3.0 or dx >= 15.0  # other lane, or a sensible gap in the same lane
        assert not any(v.crashed for v in everyone)
        assert ego.on_road


def test_cell_switches_on_reset_without_rebuild(scenario):
    env = make_env(scenario, cell="empty/normal")
    base = env.unwrapped
    env.reset(seed=0, options={"cell": CurriculumCell(density="high", motion="aggressive")})
    assert env.unwrapped is base
    assert len(base.road.vehicles) - 1 == VEHICLE_COUNTS[scenario]["high"]
    _, _, _, _, info = env.step([2, 2, 1])
    assert info["cell"] == "high/aggressive"


def test_same_seed_same_episode(scenario):
    env = make_env(scenario, cell="high/random")
    rng = np.random.default_rng(3)
    actions = [rng.integers([5, 5, 3]) for _ in range(6)]
    runs = []
    for _ in range(2):
        obs, _ = env.reset(seed=11)
        trace = [obs]
        for a in actions:
            obs, reward, term, trunc, _ = env.step(a)
            trace.append(obs)
            if term or trunc:
                break
        runs.append(np.array(trace))
    np.testing.assert_array_equal(runs[0], runs[1])
    other, _ = env.reset(seed=12)
    assert not np.array_equal(other, runs[0][0])


def test_observation_matrix_layout(scenario):
    env = make_env(scenario, cell="medium/normal")
    obs, _ = env.reset(seed=0)
    base = env.unwrapped
    n = VEHICLE_COUNTS[scenario]["medium"]
    assert obs.shape == (base.cfg.n_obs + 1, 5) and obs.dtype == np.float32
    assert env.observation_space.contains(obs)
    ego = base.vehicle
    assert obs[0, 0] == pytest.approx((base.destination[0] - ego.position[0]) / base.route_length)
    assert obs[0, 2] == pytest.approx(ego.speed / base.cfg.speed_limit)
    present = min(n, base.cfg.n_obs)
    assert np.all(obs[1 : 1 + present, 4] == 1.0) and np.all(obs[1 + present :] == 0.0)
    dist = np.hypot(obs[1 : 1 + present, 0] * base.cfg.perception_distance, obs[1 : 1 + present, 1] * 10.0)
    assert np.all(np.diff(dist) >= -1e-3)  # nearest first
    assert np.abs(obs).max() <= 5.0


def test_action_decoding_waypoints_speed_and_lane_change():
    env = make_unwrapped("overtaking")
    env.reset(seed=0)
    ego = env.vehicle
    decision = env.action_type.decode([0, 2, 1])
    assert decision.path_id == 1 and decision.v_ref == pytest.approx(0.5 * env.cfg.speed_limit)
    s = ego.position[0]
    assert s < decision.waypoint_s <= s + env.cfg.waypoint_spacing
    far = env.action_type.decode([4, 4, 2])
    assert far.path_id == 2 and far.waypoint_s == pytest.approx(decision.waypoint_s + 40.0)
    assert env.action_type.decode([0, 0, 0]).path_id == 0
    # merging: no lane change across the barrier before the merge lane
    merging = make_unwrapped("merging")
    merging.reset(seed=0)
    assert merging.vehicle.position[0] < 230
    assert merging.action_type.decode([0, 4, 0]).path_id == 2


def test_info_carries_reward_components_and_fallback_count(scenario):
    seen = []

    def reward(state: RewardState):
        seen.append(state)
        return 1.5, {"constant": 1.5}

    env = make_env(scenario, cell="low/normal", reward_fn=reward)
    env.reset(seed=0)
    _, r, _, _, info = env.step([3, 3, 1])
    assert r == 1.5 and info["reward_components"] == {"constant": 1.5}
    assert info["mpc_fallbacks"] == 0 and "outcome" not in info
    assert seen[0].density == "low" and seen[0].step == 0 and seen[0].target_speed > 0


def test_default_reward_runs_on_recorded_states(scenario):
    namespace: dict = {}
    exec(default_reward_code(scenario), namespace)
    states = record_states(scenario, 12, seed=0)
    assert len(states) == 12
    for st in states:
        total, parts = namespace["reward"](st)
        assert total == pytest.approx(sum(parts.values()))


@pytest.mark.parametrize("env_id", sorted(ENV_IDS.values()))
def test_check_env_on_every_registered_id(env_id):
    env = gym.make(env_id)
    gym_check_env(env.unwrapped, skip_render_check=True)
    sb3_check_env(env.unwrapped, warn=True)


def test_nested_config_overrides_keep_scenario_defaults():
    env = make_unwrapped("merging", config={"mpc": {"solver": "ipopt"}})
    assert env.controller.config.solver == "ipopt"
    assert env.controller.config.horizon == env.cfg.mpc.horizon == 4  # scenario default kept
    assert env.controller.config.dt == pytest.approx(env.cfg.mpc_substeps / 15)


def test_registry_and_descriptions():
    assert set(SCENARIOS) == {"merging", "overtaking", "merging_hard", "overtaking_hard"}
    text = scenario_description("merging")
    assert "ramp" in text and "high: 8 vehicle(s)" in text and "low/normal" in text
    assert "high: 3 vehicle(s)" in scenario_description("overtaking")
    hard = scenario_description("merging_hard")
    assert "high: 9 vehicle(s)" in hard and "only on the last 40 m before the barrier" in hard
    assert "high: 5 vehicle(s)" in scenario_description("overtaking_hard")


@pytest.mark.parametrize(("hard", "base"), [("merging_hard", "merging"), ("overtaking_hard", "overtaking")])
def test_a_hard_setting_is_its_task_with_more_traffic_and_the_same_reward(hard, base):
    assert default_reward_code(hard) == default_reward_code(base)
    assert get_scenario(hard).route_length == get_scenario(base).route_length
    counts = [len(make_env(name, cell="high/random", seed=1).unwrapped.road.vehicles) for name in (base, hard)]
    assert counts[1] > counts[0]  # ego + the density's vehicles
    env = gym.make(f"learningflow/{hard.replace('_', '-')}-v0")  # users load it with gymnasium.make
    env.reset(seed=0)
    env.close()


def test_merging_hard_gives_less_time_and_followers_that_cannot_brake_hard():
    env = make_env("merging_hard", cell="high/random")
    infos, _ = run_episode(env, stand, 0)
    assert infos[-1]["outcome"] == "timeout"
    assert len(infos) == get_scenario("merging_hard").max_steps == 26 < get_scenario("merging").max_steps
    others = [v for v in env.unwrapped.road.vehicles if v is not env.unwrapped.vehicle]
    assert len(others) == 9 and all(v.ACC_MAX == 3.0 for v in others)  # every style, aggressive included


def test_bad_configs_list_valid_values():
    with pytest.raises(ValueError, match="valid scenarios: merging, overtaking"):
        make_env("roundabout")
    with pytest.raises(ValueError, match="valid cells: empty/defensive"):
        make_env("merging", cell="crowded/normal")
    with pytest.raises(ValueError, match=r"valid keys: simulation_frequency, .*low_level"):
        make_env("merging", config={"vehicles_count": 3})
    with pytest.raises(ValueError, match="'mpc' or 'highway'"):
        make_env("merging", config={"low_level": "pid"})
    with pytest.raises(ValueError, match="'sqp' or 'ipopt'"):
        make_env("merging", config={"mpc": {"solver": "osqp"}})
    with pytest.raises(ValueError, match=r"mpc\.solvr; valid keys of mpc: horizon, dt, solver"):
        make_env("merging", config={"mpc": {"solvr": "ipopt"}})
    env = make_env("merging")
    with pytest.raises(ValueError, match="valid options: cell"):
        env.reset(options={"density": "high"})
    env.reset(seed=0)
    with pytest.raises(ValueError, match="3 integers"):
        env.step([7, 0, 0])


def test_sample_positions_keeps_gaps_and_fails_clearly():
    rng = np.random.default_rng(0)
    for _ in range(50):
        x = sample_positions(rng, 4, 0.0, 100.0, 20.0)
        assert np.all(np.diff(x) >= 20.0 - 1e-9) and x[0] >= 0 and x[-1] <= 100
    with pytest.raises(ValueError, match="do not fit"):
        sample_positions(rng, 6, 0.0, 50.0, 20.0)


def test_per_substep_resolving_also_drives_the_scripted_merge():
    """mpc_substeps=1 re-solves at every simulation sub-step (15 solves per policy step)."""
    env = make_env("merging", cell="empty/normal", config={"mpc_substeps": 1, "mpc": {"horizon": 15}})
    infos, _ = run_episode(env, merge, 0)
    assert infos[-1]["outcome"] == "success"
    stats = env.unwrapped.controller.stats
    assert stats.solves >= 15 * len(infos) and stats.fallbacks == 0
