"""Request bodies of the HTTP API (typed, unknown keys rejected), shared by the routes and the CLI."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, StringConstraints, field_validator, model_validator

from learningflow.rl.envs import NEnvs, default_n_envs
from learningflow.rl.evaluation import seed_ranges
from learningflow.rl.presets import METHODS
from learningflow.rl.schedule import REWARD_INTERVAL, SEED_STRIDE, STAGE_EPISODES, TOTAL_EPISODES, RunSchedule
from learningflow.rl.selection import Selection
from learningflow.rl.settings import Algorithm, EpsSchedule
from learningflow.sim.scenarios import SCENARIOS
from learningflow.store.models import Role

AgentTeam = Literal["offline", "openai", "replay"]  # learningflow.agents.registry.TEAMS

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
        if "\x00" in value:  # PostgreSQL text cannot hold it
            raise ValueError("text holds a NUL character (\\u0000), which the database cannot store; remove it")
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
    agent_team: AgentTeam = "offline"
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
    selection: Selection = Field(
        default_factory=Selection,
        description="the run's final policy: the best of its last `last` checkpoints on validation seeds (1: latest)",
    )
    n_envs: NEnvs = Field(default_factory=default_n_envs)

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
        if self.selection.active:  # the validation seeds (its own scenario's cells) must not be ones it trains on
            last = self.seed + SEED_STRIDE * -(-self.total_episodes // self.stage_episodes) - 1
            for scenario, density, lo, hi in seed_ranges([self.scenario], self.selection.episodes, self.selection.seed):
                if lo <= last and self.seed <= hi:
                    raise ValueError(
                        f"selection.seed: the validation seeds of {scenario}/{density} ({lo}-{hi}) overlap this "
                        f"run's training seeds ({self.seed}-{last}); move selection.seed above {last}"
                    )
        return self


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
    """Evaluate the run's final policy (its selection rule over its checkpoints): episodes per S/C/TO cell, and the
    scenarios (default: the paper's two and the run's own)."""

    episodes_per_cell: int = Field(default=100, ge=1, le=1000)
    scenarios: list[str] | None = Field(default=None, max_length=10)


class ReplayCreate(RequestBody):
    """Which policy to replay: a stage's checkpoint (default: the latest) or a reward candidate's short-evaluation
    policy (proposal_id and candidate); in which cell (default: the stage's or proposal's), with which seed."""

    stage_index: int | None = Field(default=None, ge=0)
    cell: str | None = None
    seed: int = Field(default=0, ge=0, le=2**31 - 1)
    proposal_id: int | None = Field(default=None, ge=1)
    candidate: int | None = Field(default=None, ge=0)

    @model_validator(mode="after")
    def _candidate_of_a_proposal(self) -> ReplayCreate:
        if (self.proposal_id is None) != (self.candidate is None):
            raise ValueError("give proposal_id and candidate together (a reward candidate's policy), or neither")
        return self


class TokenCreate(RequestBody):
    """A new API token for the caller."""

    name: str = Field(min_length=1, max_length=100, description="what the token is for, e.g. 'ci'")


class UserCreate(RequestBody):
    """A new account (admin only)."""

    username: str = Field(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_.@-]+$")
    password: str = Field(min_length=PASSWORD_MIN_LENGTH, max_length=PASSWORD_MAX_LENGTH)
    role: Role = Role.viewer


class UserUpdate(RequestBody):
    """Change an account (admin only): role, disabled, password (a reset of another account's password forces a
    change at its next login unless must_change_password is false); what is left out stays."""

    role: Role | None = None
    disabled: bool | None = None
    password: str | None = Field(default=None, min_length=PASSWORD_MIN_LENGTH, max_length=PASSWORD_MAX_LENGTH)
    must_change_password: bool | None = None


class RunAnnotate(RequestBody):
    """A person's labels on a run: tags, free-text notes, archived (hidden from the list); what is left out stays."""

    tags: list[Annotated[str, StringConstraints(strip_whitespace=True, min_length=1, max_length=30)]] | None = Field(
        default=None, max_length=20
    )
    notes: str | None = Field(default=None, max_length=10_000)
    archived: bool | None = None


class RunQuery(RequestBody):
    """Which runs to list: search by name, filter by state / scenario / method / algorithm / agent team, sort,
    and a page of them (no page asked: every match)."""

    q: str = Field(default="", max_length=200, description="part of the run's name (any case)")
    state: Literal["planning", "awaiting_review", "training", "paused", "done", "failed", "stopped", ""] = ""
    scenario: str = Field(default="", max_length=50)
    method: str = Field(default="", max_length=50)
    algorithm: str = Field(default="", max_length=10)
    agent_team: str = Field(default="", max_length=20)
    tag: str = Field(default="", max_length=30, description="runs carrying this tag")
    archived: bool = Field(default=False, description="list the archived runs instead of the others")
    sort: Literal["newest", "oldest", "name", "state"] = "newest"
    page: int | None = Field(default=None, ge=1, le=1_000_000)
    per_page: int = Field(default=50, ge=1, le=500)


class PasswordChange(RequestBody):
    """Change your own password: the current one proves it is you."""

    current_password: str = Field(min_length=1, max_length=PASSWORD_MAX_LENGTH)
    new_password: str = Field(min_length=PASSWORD_MIN_LENGTH, max_length=PASSWORD_MAX_LENGTH)


PARTS = (RunQuery,)  # read from the query string, not a body


def request_models(namespace: dict, parts: tuple = ()) -> tuple[type[RequestBody], ...]:
    """The request bodies a module defines (every RequestBody subclass but the nested or query-string parts)."""
    return tuple(
        m
        for m in list(namespace.values())
        if isinstance(m, type) and issubclass(m, RequestBody) and m is not RequestBody and m not in parts
    )


REQUEST_MODELS = request_models(globals(), PARTS)
