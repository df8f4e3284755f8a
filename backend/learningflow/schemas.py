"""API payloads (typed, unknown keys rejected) shared by the HTTP routes and the CLI."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from learningflow.rl.presets import METHODS, get_preset
from learningflow.rl.settings import REWARD_INTERVAL, Algorithm, EpsSchedule
from learningflow.sim.scenarios import SCENARIOS


class RunCreate(BaseModel):
    """A new run: scenario, budget, stage length and approval mode."""

    model_config = ConfigDict(extra="forbid")

    name: str = Field(default="", max_length=200)
    scenario: str = "merging"
    total_episodes: int = Field(default=200, ge=1, le=1_000_000)
    stage_episodes: int = Field(default=20, ge=1, le=100_000)
    approval_mode: Literal["manual", "auto_curriculum", "auto"] = "manual"
    agent_team: Literal["offline", "openai", "replay"] = "offline"
    seed: int = Field(default=0, ge=0, le=2**31 - 1)
    method: str = "learningflow"  # a preset of rl.presets: vanilla, learningflow, ...
    algorithm: Algorithm = "ppo"
    reward_candidates: int = Field(default=1, ge=1, le=16)  # K reward programs per round
    rank_episodes: int = Field(default=4, ge=1, le=1000)  # short evaluation per candidate when K > 1
    reward_interval: int = Field(
        default=REWARD_INTERVAL,
        ge=1,
        le=1_000_000,
        description="N_R: episodes between reward revisions; the curriculum is re-planned every stage "
        "(stage_episodes = N_C). At or below stage_episodes the reward is revised every stage.",
    )
    eps_schedule: EpsSchedule = Field(
        default_factory=EpsSchedule, description="eps of the curriculum at stage i: max(floor, start * decay**i)"
    )

    @field_validator("scenario")
    @classmethod
    def _known_scenario(cls, value: str) -> str:
        if value not in SCENARIOS:
            raise ValueError(f"unknown scenario {value!r}; valid scenarios: {', '.join(SCENARIOS)}")
        return value

    @field_validator("method")
    @classmethod
    def _known_method(cls, value: str) -> str:
        if value not in METHODS:
            raise ValueError(f"unknown method {value!r}; valid methods: {', '.join(METHODS)}")
        return value

    @model_validator(mode="after")
    def _method_fits_budget(self) -> RunCreate:
        if self.stage_episodes <= self.total_episodes:
            get_preset(self.method).check_budget(-(-self.total_episodes // self.stage_episodes))
        return self

    @model_validator(mode="after")
    def _stage_fits_budget(self) -> RunCreate:
        if self.stage_episodes > self.total_episodes:
            raise ValueError("stage_episodes must not exceed total_episodes")
        return self


class Approve(BaseModel):
    """Approve a proposal as it is, or with edited reward code."""

    model_config = ConfigDict(extra="forbid")

    reward_code: str | None = Field(default=None, max_length=50_000)
    comment: str = Field(default="", max_length=5_000)


class Reject(BaseModel):
    model_config = ConfigDict(extra="forbid")

    comment: str = Field(min_length=1, max_length=5_000)

    @field_validator("comment")
    @classmethod
    def _not_blank(cls, value: str) -> str:
        if not value.strip():
            raise ValueError("a rejection needs a comment telling the agents what to change")
        return value


class RunUpdate(BaseModel):
    """Change a living run: its approval policy."""

    model_config = ConfigDict(extra="forbid")

    approval_mode: Literal["manual", "auto_curriculum", "auto"]


class RunAction(BaseModel):
    """Pause, resume or stop a run (acted on at the next stage boundary while it trains)."""

    model_config = ConfigDict(extra="forbid")

    action: Literal["pause", "resume", "stop"]
