"""Every algorithm trains a stage and resumes (tiny nets, a few hundred steps); action wrappers decode."""

from __future__ import annotations

import itertools
import os

import gymnasium as gym
import numpy as np
import pytest
from learningflow.rl.actions import FlatDiscreteActions, RelaxedActions
from learningflow.rl.trainer import train_stage
from learningflow.sim.scenarios import make_env

from tests.rl.helpers import FAST_ENV, spec


class Recorder(gym.Env):
    """Keeps the last action it was given (to look at what a wrapper decodes to)."""

    observation_space = gym.spaces.Discrete(1)

    def __init__(self, space):
        self.action_space = space
        self.last = None

    def step(self, action):
        self.last = action
        return 0, 0.0, False, False, {}

    def reset(self, *, seed=None, options=None):
        return 0, {}


def test_flat_actions_cover_multidiscrete_one_to_one():
    env = FlatDiscreteActions(Recorder(gym.spaces.MultiDiscrete([5, 5, 3])))
    assert env.action_space == gym.spaces.Discrete(75)
    decoded = set()
    for a in range(75):
        env.step(a)
        decoded.add(tuple(env.env.last))
    assert decoded == set(itertools.product(range(5), range(5), range(3)))


def test_relaxed_actions_decode_bins_to_each_sub_action():
    env = RelaxedActions(Recorder(gym.spaces.MultiDiscrete([5, 5, 3])))
    assert env.action_space.shape == (3,)
    env.step(np.array([-1.0, 1.0, 0.0]))
    assert tuple(env.env.last) == (0, 4, 1)
    env.step(np.array([-0.59, 0.39, -0.34]))
    assert tuple(env.env.last) == (1, 3, 0)
    seen = set()
    for x in np.linspace(-1, 1, 301):
        env.step(np.array([x, x, x]))
        seen.add(tuple(env.env.last))
    assert {s[2] for s in seen} == {0, 1, 2} and {s[0] for s in seen} == set(range(5))


def test_wrappers_work_on_a_plain_discrete_space():
    flat = FlatDiscreteActions(Recorder(gym.spaces.Discrete(5)))
    flat.step(3)
    assert flat.action_space == gym.spaces.Discrete(5) and flat.env.last == 3
    relaxed = RelaxedActions(Recorder(gym.spaces.Discrete(5)))
    relaxed.step(np.array([1.0]))
    assert relaxed.env.last == 4


def test_wrapped_scenario_env_steps():
    for wrapper, action in ((FlatDiscreteActions, 74), (RelaxedActions, np.zeros(3, dtype=np.float32))):
        env = wrapper(make_env("merging", config=FAST_ENV, seed=0))
        env.reset(seed=0)
        env.step(action)


@pytest.mark.parametrize("algorithm", ["ppo", "a2c", "dqn", "sac"])
def test_algorithm_trains_and_resumes(tmp_path, algorithm):
    records: list = []
    s0 = train_stage(spec(tmp_path / "s0.zip", algorithm=algorithm, episodes=3), records.extend)
    s1 = train_stage(
        spec(tmp_path / "s1.zip", ckpt_in=s0.checkpoint, algorithm=algorithm, episodes=3, first=3, seed=8),
        records.extend,
    )
    assert [r.index for r in records] == list(range(6))
    assert {r.outcome for r in records} <= {"success", "collision", "timeout"}
    assert s1.timesteps == sum(r.length for r in records) > s0.timesteps
    assert (s1.state.algorithm, s1.state.episodes, s1.state.stages) == (algorithm, 6, 2)


def test_two_env_processes(tmp_path):
    records: list = []
    result = train_stage(spec(tmp_path / "s0.zip", episodes=3, n_envs=2), records.extend)
    assert result.episodes == 3 and [r.index for r in records] == [0, 1, 2]
    assert [r.timestep for r in records] == sorted(r.timestep for r in records) and records[
        -1
    ].timestep <= result.timesteps


@pytest.mark.skipif(not hasattr(os, "sched_getaffinity") or len(os.sched_getaffinity(0)) < 2, reason="needs 2 cores")
def test_env_processes_get_a_core_each_unless_there_are_more_than_cores():
    from learningflow.rl.envs import build_vec_env

    cpus = sorted(os.sched_getaffinity(0))
    for n, pinned in ((2, True), (len(cpus) + 1, False)):
        env = build_vec_env("overtaking", reward_code=None, cell="low/normal", eps=0.0, seed=0, n_envs=n)
        try:
            affinity = [os.sched_getaffinity(p.pid) for p in env.venv.processes]
        finally:
            env.close()
        if pinned:
            assert affinity == [{cpus[0]}, {cpus[1]}]
        else:
            assert all(a == set(cpus) for a in affinity)
