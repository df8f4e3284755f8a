"""PPO defaults of the paper and the separate actor/critic learning rates."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from learningflow.rl.algorithms import build_model
from learningflow.rl.envs import build_vec_env
from learningflow.rl.settings import AlgoSettings, parse_settings

from tests.rl.helpers import FAST_ENV


@pytest.fixture
def env():
    env = build_vec_env(
        "overtaking", reward_code=None, cell="low/normal", eps=0.0, seed=0, n_envs=1, env_config=FAST_ENV
    )
    yield env
    env.close()


def test_paper_defaults():
    s = AlgoSettings()
    assert (s.algorithm, s.net_arch, s.gamma, s.clip_range, s.actor_lr, s.critic_lr) == (
        "ppo",
        (256, 128),
        0.99,
        0.2,
        5e-4,
        1e-3,
    )


def test_actor_and_critic_learn_at_their_own_rates(env):
    model = build_model(AlgoSettings(n_steps=32, batch_size=16, n_epochs=1), env, seed=0)
    policy = model.policy
    assert [layer.out_features for layer in policy.mlp_extractor.policy_net if hasattr(layer, "out_features")] == [
        256,
        128,
    ]
    assert [layer.out_features for layer in policy.mlp_extractor.value_net if hasattr(layer, "out_features")] == [
        256,
        128,
    ]
    model.learn(64)  # SB3 resets every group's lr to the schedule value before each update
    groups = policy.optimizer.param_groups
    assert [g["lr"] for g in groups] == pytest.approx([5e-4, 1e-3])
    critic = {id(p) for p in [*policy.mlp_extractor.value_net.parameters(), *policy.value_net.parameters()]}
    assert {id(p) for p in groups[1]["params"]} == critic
    assert not critic & {id(p) for p in groups[0]["params"]}
    assert sum(len(g["params"]) for g in groups) == len(list(policy.parameters()))


@pytest.mark.parametrize("algorithm", ["ppo", "a2c"])
def test_entropy_bonus_reaches_the_learner(env, algorithm):
    assert AlgoSettings().ent_coef == 0.0  # the paper states no entropy bonus: SB3's default
    model = build_model(AlgoSettings(algorithm=algorithm, ent_coef=0.02, n_steps=32, batch_size=16), env, seed=0)
    assert model.ent_coef == 0.02
    with pytest.raises(ValueError, match="ent_coef"):
        parse_settings(AlgoSettings, {"ent_coef": -0.1})


def test_unknown_setting_lists_valid_keys():
    with pytest.raises(ValueError, match="unknown AlgoSettings key.*'lr'.*valid keys: algorithm"):
        parse_settings(AlgoSettings, {"lr": 1e-3})
    with pytest.raises(ValueError, match="algorithm"):
        parse_settings(AlgoSettings, {"algorithm": "trpo"})


def test_configure_torch_skips_distribution_checks_without_changing_a_sample(env):
    """The checks configure_torch turns off only validate: the same seed draws the same actions and log-probs."""
    import torch
    from learningflow.rl.torch_setup import configure_torch

    model = build_model(AlgoSettings(n_steps=32, batch_size=16, n_epochs=1), env, seed=0)
    obs = torch.as_tensor(np.stack([env.observation_space.sample() for _ in range(8)]))
    before = torch.distributions.Distribution._validate_args
    draws = []
    try:
        for validate in (True, False):
            torch.distributions.Distribution.set_default_validate_args(validate)
            torch.manual_seed(3)
            with torch.no_grad():
                draws.append(model.policy(obs))
        configure_torch()
        assert torch.distributions.Distribution._validate_args is False
        assert torch.get_num_threads() == 1
    finally:
        torch.distributions.Distribution.set_default_validate_args(before)
    (a1, v1, lp1), (a2, v2, lp2) = draws
    assert torch.equal(a1, a2) and torch.equal(v1, v2) and torch.equal(lp1, lp2)


def test_configure_torch_turns_on_deterministic_algorithms_without_importing_the_compiler():
    """In a fresh process (the flag is process-wide): the eager flag is on, and torch._inductor, which only
    torch.compile reads and which costs seconds to import, stays unimported."""
    probe = (
        "import sys, torch\n"
        "from learningflow.rl.torch_setup import configure_torch\n"
        "assert not torch.are_deterministic_algorithms_enabled()\n"
        "configure_torch(deterministic=True)\n"
        "print(torch.are_deterministic_algorithms_enabled(), 'torch._inductor' in sys.modules)\n"
    )
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True).stdout
    assert out.split() == ["True", "False"]
