"""Build an SB3 learner from AlgoSettings: PPO (paper), A2C, DQN (flat actions), SAC (relaxed actions)."""

from __future__ import annotations

from stable_baselines3 import A2C, DQN, PPO, SAC
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.vec_env import VecEnv

from learningflow.rl.policies import SplitLRActorCriticPolicy
from learningflow.rl.settings import AlgoSettings

ALGO_CLASSES: dict[str, type[BaseAlgorithm]] = {"ppo": PPO, "a2c": A2C, "dqn": DQN, "sac": SAC}


def build_model(settings: AlgoSettings, env: VecEnv, seed: int) -> BaseAlgorithm:
    """A fresh learner on `env` (CPU, fixed seed)."""
    s = settings
    arch = list(s.net_arch)
    common = {"gamma": s.gamma, "seed": seed, "device": "cpu", "verbose": 0}
    if s.algorithm in ("ppo", "a2c"):
        policy_kwargs = {"net_arch": {"pi": arch, "vf": arch}, "critic_lr_scale": s.critic_lr / s.actor_lr}
        if s.algorithm == "ppo":
            return PPO(
                SplitLRActorCriticPolicy,
                env,
                learning_rate=s.actor_lr,
                n_steps=s.n_steps,
                batch_size=s.batch_size,
                n_epochs=s.n_epochs,
                clip_range=s.clip_range,
                ent_coef=s.ent_coef,
                policy_kwargs=policy_kwargs,
                **common,
            )
        return A2C(
            SplitLRActorCriticPolicy,
            env,
            learning_rate=s.actor_lr,
            n_steps=min(s.n_steps, 8),
            ent_coef=s.ent_coef,
            policy_kwargs=policy_kwargs,
            **common,
        )
    off_policy = {
        "learning_rate": s.learning_rate,
        "buffer_size": s.buffer_size,
        "batch_size": s.batch_size,
        "learning_starts": s.learning_starts,
        "policy_kwargs": {"net_arch": arch},
    }
    if s.algorithm == "dqn":
        return DQN("MlpPolicy", env, **off_policy, **common)
    return SAC("MlpPolicy", env, **off_policy, **common)
