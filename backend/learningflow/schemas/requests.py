"""Request bodies of the HTTP API (typed, unknown keys rejected), shared by the routes and the CLI."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from learningflow.rl.presets import METHODS
from learningflow.rl.schedule import REWARD_INTERVAL, STAGE_EPISODES, TOTAL_EPISODES, RunSchedule
from learningflow.rl.settings import Algorithm, EpsSchedule
from learningflow.sim.scenarios import SCENARIOS
from learningflow.store.models import Role

# learningflow.auth.passwords.MIN_LENGTH / MAX_LENGTH, restated here: auth sits above the schemas in the layer
# order (tests/api/test_openapi.py checks the two stay equal).
PASSWORD_MIN_LENGTH = 8
PASSWORD_MAX_LENGTH = 256


def _valid_text(value: object) -> object:
    """Refuse text no database or JSON encoder can hold: a lone UTF-16 surrogate (from a "\\ud800" escape)."""
    if isinstance(value, str):
        try:
            value.encode("utf-8")
        except UnicodeEncodeError:
            message = "text holds an unpaired surrogate (a lone \\ud800-\\udfff escape); send valid UTF-8"
            raise ValueError(message) from None
    elif isinstance(value, dict):
        for key, item in value.items():
            _valid_text(key)
            _valid_text(item)
    elif isinstance(value, list | tuple):
        for item in value:
            _valid_text(item)
    return value


class RequestBody(BaseModel):
    """Base of every request body: unknown keys, NaN / Infinity and unpaired surrogates are 422s naming the field."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    @field_validator("*", mode="before")
    @classmethod
    def _text_is_valid(cls, value: object) -> object:
        return _valid_text(value)


class RunCreate(RequestBody):
    """A new run: scenario, budget, stage length and approval mode."""

    name: str = Field(default="", max_length=200)
    scenario: str = "merging"
    total_episodes: int = Field(default=TOTAL_EPISODES, ge=1, le=1_000_000)
    stage_episodes: int = Field(default=STAGE_EPISODES, ge=1, le=100_000, description="N_C: episodes per stage")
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
    def _schedule_fits_budget(self) -> RunCreate:
        problem = RunSchedule.misfit(self.method, self.total_episodes, self.stage_episodes)
        if problem:
            raise ValueError(problem)
        return self


class Approve(RequestBody):
    """Approve a proposal as it is, or with edited reward code."""

    reward_code: str | None = Field(default=None, max_length=50_000)
    comment: str = Field(default="", max_length=5_000)


class Reject(RequestBody):
    comment: str = Field(min_length=1, max_length=5_000)

    @field_validator("comment")
    @classmethod
    def _not_blank(cls, value: str) -> str:
        if not value.strip():
            raise ValueError("a rejection needs a comment telling the agents what to change")
        return value


class RunUpdate(RequestBody):
    """Change a living run: its approval policy."""

    approval_mode: Literal["manual", "auto_curriculum", "auto"]


class RunAction(RequestBody):
    """Pause, resume or stop a run (acted on at the next stage boundary while it trains)."""

    action: Literal["pause", "resume", "stop"]


class CodeCheck(RequestBody):
    """Edited reward code to check (static checks and a dry run) before approving it."""

    reward_code: str = Field(min_length=1, max_length=50_000)


class EvaluationRequest(RequestBody):
    """Evaluate the latest checkpoint: episodes per S/C/TO cell, and the scenarios (default: all)."""

    episodes_per_cell: int = Field(default=100, ge=1, le=1000)
    scenarios: list[str] | None = Field(default=None, max_length=10)


class ReplayCreate(RequestBody):
    """Which stage's checkpoint to replay (default: the latest), in which cell (default: the stage's), seed."""

    stage_index: int | None = Field(default=None, ge=0)
    cell: str | None = None
    seed: int = Field(default=0, ge=0, le=2**31 - 1)


class TokenCreate(RequestBody):
    """A new API token for the caller."""

    name: str = Field(min_length=1, max_length=100, description="what the token is for, e.g. 'ci'")


class UserCreate(RequestBody):
    """A new account (admin only)."""

    username: str = Field(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_.@-]+$")
    password: str = Field(min_length=PASSWORD_MIN_LENGTH, max_length=PASSWORD_MAX_LENGTH)
    role: Role = Role.viewer


class UserUpdate(RequestBody):
    """Change an account (admin only): role, disabled, password; what is left out stays."""

    role: Role | None = None
    disabled: bool | None = None
    password: str | None = Field(default=None, min_length=PASSWORD_MIN_LENGTH, max_length=PASSWORD_MAX_LENGTH)


# Every request body model of this module (the API tests check each is documented and rejects unknown keys).
REQUEST_MODELS: tuple[type[RequestBody], ...] = tuple(
    m for m in list(globals().values()) if isinstance(m, type) and issubclass(m, RequestBody) and m is not RequestBody
)
