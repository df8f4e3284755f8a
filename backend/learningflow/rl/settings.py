"""Typed training settings (paper defaults); unknown keys fail with the valid ones listed."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

Algorithm = Literal["ppo", "a2c", "dqn", "sac"]
ALGORITHMS: tuple[str, ...] = ("ppo", "a2c", "dqn", "sac")


class AlgoSettings(BaseModel):
    """Learner settings; actor/critic rates are used by PPO/A2C, `learning_rate` by DQN/SAC."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    algorithm: Algorithm = "ppo"
    net_arch: tuple[int, ...] = (256, 128)  # hidden sizes of the actor and of the critic MLP
    gamma: float = Field(0.99, gt=0, le=1)
    clip_range: float = Field(0.2, gt=0)  # PPO
    ent_coef: float = Field(0.0, ge=0)  # PPO/A2C entropy bonus in the loss (the paper states none; SB3's default 0)
    actor_lr: float = Field(5e-4, gt=0)  # PPO/A2C policy network
    critic_lr: float = Field(1e-3, gt=0)  # PPO/A2C value network
    learning_rate: float = Field(5e-4, gt=0)  # DQN/SAC
    n_steps: int = Field(128, ge=1)  # PPO/A2C rollout length per env (A2C uses min(n_steps, 8))
    batch_size: int = Field(64, ge=1)  # PPO minibatch, DQN/SAC batch
    n_epochs: int = Field(5, ge=1)  # PPO
    buffer_size: int = Field(50_000, ge=1)  # DQN/SAC replay buffer (kept in the checkpoint)
    learning_starts: int = Field(100, ge=0)  # DQN/SAC random steps before learning


class EpsSchedule(BaseModel):
    """eps of the epsilon-greedy curriculum: start * decay**stage, never below floor."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    start: float = Field(0.3, ge=0, le=1)
    decay: float = Field(0.8, gt=0, le=1)
    floor: float = Field(0.05, ge=0, le=1)

    @model_validator(mode="after")
    def _floor_below_start(self) -> EpsSchedule:
        if self.floor > self.start:
            raise ValueError(f"eps floor ({self.floor}) must not exceed eps start ({self.start})")
        return self

    def at(self, stage_index: int) -> float:
        return max(self.floor, self.start * self.decay**stage_index)


def parse_settings(cls: type[BaseModel], data: dict | None) -> BaseModel:
    """Validate a settings dict; an unknown key fails with the list of valid keys."""
    data = dict(data or {})
    unknown = sorted(set(data) - set(cls.model_fields))
    if unknown:
        raise ValueError(f"unknown {cls.__name__} key(s) {unknown}; valid keys: {', '.join(cls.model_fields)}")
    try:
        return cls.model_validate(data)
    except ValidationError as exc:
        raise ValueError(f"invalid {cls.__name__}: {exc}") from exc
