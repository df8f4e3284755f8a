"""Tiny budgets for RL tests: small nets, highway-env's own low-level controller (fast), one env."""

from __future__ import annotations

from pathlib import Path

from learningflow.rl.settings import AlgoSettings
from learningflow.rl.trainer import StageSpec

FAST_ENV = {"low_level": "highway"}


def tiny(algorithm: str = "ppo") -> AlgoSettings:
    return AlgoSettings(algorithm=algorithm, net_arch=(16,), n_steps=32, batch_size=16, n_epochs=2, learning_starts=16)


def spec(
    out: Path,
    *,
    ckpt_in: Path | None = None,
    episodes: int = 3,
    seed: int = 7,
    algorithm: str = "ppo",
    first: int = 0,
    scenario: str = "overtaking",
    **kw,
) -> StageSpec:
    return StageSpec(
        scenario=scenario,
        reward_code=None,
        cell="low/normal",
        episodes=episodes,
        first_episode=first,
        eps=kw.pop("eps", 0.3),
        seed=seed,
        checkpoint_in=ckpt_in,
        checkpoint_out=out,
        algo=tiny(algorithm),
        n_envs=kw.pop("n_envs", 1),
        env_config=FAST_ENV,
        **kw,
    )
