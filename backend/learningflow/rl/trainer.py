"""Train PPO for one stage: load the last checkpoint, train N episodes, save atomically, return."""

from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass, field
from pathlib import Path

import torch
from stable_baselines3 import PPO
from stable_baselines3.common.vec_env import DummyVecEnv

from learningflow.rl.curriculum import EpsGreedyCurriculum
from learningflow.rl.recording import EpisodeSink, StageCallback
from learningflow.sim.curriculum import CurriculumCell
from learningflow.sim.scenarios import make_env


class CheckpointError(RuntimeError):
    """A checkpoint that is missing or cannot be loaded."""


@dataclass
class PPOSettings:
    """Paper defaults (actor/critic 256-128, gamma 0.99, clip 0.2); n_steps small for short stages."""

    n_steps: int = 128
    batch_size: int = 64
    n_epochs: int = 5
    learning_rate: float = 5e-4
    gamma: float = 0.99
    clip_range: float = 0.2
    net_arch: list[int] = field(default_factory=lambda: [256, 128])


@dataclass
class StageSpec:
    scenario: str
    reward_code: str
    cell: str
    episodes: int
    first_episode: int
    eps: float
    seed: int
    checkpoint_in: Path | None
    checkpoint_out: Path
    ppo: PPOSettings = field(default_factory=PPOSettings)


@dataclass
class StageResult:
    episodes: int
    timesteps: int
    checkpoint: Path
    sha256: str


def _build_env(spec: StageSpec):
    from learningflow.agents.sandbox import compile_reward

    def factory():
        env = make_env(spec.scenario, reward_fn=compile_reward(spec.reward_code))
        return EpsGreedyCurriculum(env, CurriculumCell.parse_key(spec.cell), spec.eps, seed=spec.seed)

    return DummyVecEnv([factory])


def train_stage(spec: StageSpec, sink: EpisodeSink) -> StageResult:
    """One stage of PPO under one reward program and one approved curriculum cell."""
    torch.set_num_threads(1)
    env = _build_env(spec)
    env.seed(spec.seed)
    if spec.checkpoint_in is not None:
        if not spec.checkpoint_in.exists():
            raise CheckpointError(f"checkpoint {spec.checkpoint_in} is missing; rerun the previous stage")
        try:
            model = PPO.load(spec.checkpoint_in, env=env, device="cpu")
        except Exception as exc:  # a truncated or foreign file
            raise CheckpointError(f"checkpoint {spec.checkpoint_in} cannot be loaded: {exc}") from exc
    else:
        p = spec.ppo
        model = PPO(
            "MlpPolicy",
            env,
            n_steps=p.n_steps,
            batch_size=p.batch_size,
            n_epochs=p.n_epochs,
            learning_rate=p.learning_rate,
            gamma=p.gamma,
            clip_range=p.clip_range,
            policy_kwargs={"net_arch": {"pi": p.net_arch, "vf": p.net_arch}},
            seed=spec.seed,
            device="cpu",
            verbose=0,
        )
    callback = StageCallback(spec.episodes, spec.first_episode, sink)
    model.learn(total_timesteps=10**9, callback=callback, reset_num_timesteps=False, progress_bar=False)
    sha = save_atomically(model, spec.checkpoint_out)
    env.close()
    return StageResult(
        episodes=callback.done, timesteps=int(model.num_timesteps), checkpoint=spec.checkpoint_out, sha256=sha
    )


def save_atomically(model: PPO, path: Path) -> str:
    """Write to a temporary file, fsync, rename: a crash never leaves half a checkpoint."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp.zip")
    model.save(tmp)
    with open(tmp, "rb") as fh:
        digest = hashlib.file_digest(fh, "sha256").hexdigest()
        os.fsync(fh.fileno())
    os.replace(tmp, path)
    return digest
