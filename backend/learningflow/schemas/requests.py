"""Request bodies of the HTTP API (typed, unknown keys rejected), shared by the routes and the CLI."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, StringConstraints, ValidationInfo, field_validator, model_validator

from learningflow.rl.envs import MAX_N_ENVS, default_n_envs
from learningflow.rl.evaluation import CELL_SEED_STRIDE, EVAL_SEED_BASE, seed_ranges
from learningflow.rl.presets import GRID_PRESETS, METHODS
from learningflow.rl.schedule import REWARD_INTERVAL, SEED_STRIDE, STAGE_EPISODES, TOTAL_EPISODES, RunSchedule
from learningflow.rl.selection import Selection
from learningflow.rl.settings import ALGORITHMS, Algorithm, EpsSchedule
from learningflow.settings import get_settings
from learningflow.sim.scenarios import PAPER_SCENARIOS, SCENARIOS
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


N_ENVS_HELP = (
    "environment processes every stage of a run trains with, fixed when the run is created: PPO's rollout is "
    "n_steps x n_envs and env i plays seed + i, so the number is part of the learner and every stage, on any worker, "
    "trains alike; default: the cores of the process creating the run (LEARNINGFLOW_N_ENVS overrides)"
)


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
    n_envs: int = Field(default_factory=default_n_envs, ge=1, le=MAX_N_ENVS, description=N_ENVS_HELP)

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
        if self.selection.active:  # the validation seeds must not be ones this run trains on
            last = self.seed + SEED_STRIDE * -(-self.total_episodes // self.stage_episodes) - 1
            ranges = seed_ranges(list(SCENARIOS), self.selection.episodes, self.selection.seed)
            lo, hi = min(r[2] for r in ranges), max(r[3] for r in ranges)
            if lo <= last and self.seed <= hi:
                raise ValueError(
                    f"selection.seed: the validation seeds ({lo}-{hi}) overlap this run's training seeds "
                    f"({self.seed}-{last}); move selection.seed above {last}"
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


EXPERIMENT_DEFAULT_GRID = {
    "scenarios": list(PAPER_SCENARIOS),
    "methods": ["vanilla", "learningflow"],
    "algorithms": ["ppo"],
}
GRID_CHOICES = {"scenarios": SCENARIOS, "methods": METHODS, "algorithms": ALGORITHMS}
EVAL_SEED_MAX = 2**40  # reset seeds are arbitrary non-negative integers; this keeps them readable
DEFAULT_BUDGETS = (500, 1000, 2000)  # equal budgets every method's policy is evaluated at (the paper's claim)
EXPERIMENT_SELECT_LAST = 3  # each budget's policy: the best of the last 3 checkpoints on the validation seeds
EXPERIMENT_REWARD_CANDIDATES = 2  # a reward revision is ranked against an alternative before it replaces the active one
EXPERIMENT_RANK_EPISODES = 10  # short-evaluation episodes per candidate


class ExperimentCreate(RequestBody):
    """A grid of runs: scenarios x methods x algorithms x seeds, one budget, evaluated on fixed seeds.

    A `preset` (table1, table2) fills the grid lists left out; the stored spec holds the lists resolved."""

    name: str = Field(default="", max_length=200)
    preset: Literal["table1", "table2"] | None = Field(
        default=None, description="table1: the five methods with PPO; table2: DQN and SAC with and without LearningFlow"
    )
    scenarios: list[str] | None = Field(default=None, max_length=10, validate_default=True)
    methods: list[str] | None = Field(default=None, max_length=10, validate_default=True)
    algorithms: list[str] | None = Field(default=None, max_length=10, validate_default=True)
    seeds: list[int] = Field(default=[0, 1, 2], min_length=1, max_length=200, description="training seeds, distinct")
    total_episodes: int = Field(default=TOTAL_EPISODES, ge=1, le=1_000_000, description="episode budget of every run")
    stage_episodes: int = Field(default=STAGE_EPISODES, ge=1, le=100_000, description="N_C: episodes per stage")
    reward_interval: int = Field(default=REWARD_INTERVAL, ge=1, le=1_000_000, description="N_R")
    eval_episodes: int = Field(default=100, ge=1, le=CELL_SEED_STRIDE, description="evaluation episodes per cell")
    eval_seed: int = Field(
        default=EVAL_SEED_BASE,
        ge=0,
        le=EVAL_SEED_MAX,
        description=f"first evaluation seed: cell k of the matrix uses eval_seed + {CELL_SEED_STRIDE} k + episode",
    )
    review: Literal["auto", "manual"] = Field(
        default="auto", description="auto: every proposal approved by itself; manual: a person reviews the agents' runs"
    )
    agent_team: AgentTeam = "offline"
    budgets: list[int] | None = Field(
        default=None,
        max_length=20,
        description="episode budgets whose policies are evaluated (default: 500, 1000, 2000 below total_episodes, "
        "and total_episodes, which is always one)",
    )
    selection: Selection = Field(
        default_factory=lambda: Selection(last=EXPERIMENT_SELECT_LAST),
        description="each budget's policy: the best of the last checkpoints within it on validation seeds",
    )
    reward_candidates: int = Field(
        default=EXPERIMENT_REWARD_CANDIDATES, ge=1, le=16, description="K reward programs per round (agent methods)"
    )
    rank_episodes: int = Field(
        default=EXPERIMENT_RANK_EPISODES, ge=1, le=1000, description="short evaluation per candidate"
    )
    n_envs: int = Field(default_factory=default_n_envs, ge=1, le=MAX_N_ENVS, description=N_ENVS_HELP)

    @field_validator("seeds")
    @classmethod
    def _distinct_seeds(cls, seeds: list[int]) -> list[int]:
        repeated = sorted({s for s in seeds if seeds.count(s) > 1})
        if repeated:
            raise ValueError(f"seeds must be distinct; repeated: {', '.join(map(str, repeated))}")
        if any(not 0 <= s <= 2**31 - 1 for s in seeds):
            raise ValueError("every seed must be between 0 and 2147483647")
        return seeds

    @field_validator("scenarios", "methods", "algorithms")
    @classmethod
    def _grid_values(cls, values: list[str] | None, info: ValidationInfo) -> list[str]:
        """Left out: the preset's list (or the default grid's); given: known names, each once."""
        if values is None:
            preset = info.data.get("preset")
            return list((GRID_PRESETS[preset].model_dump() if preset else EXPERIMENT_DEFAULT_GRID)[info.field_name])
        valid = GRID_CHOICES[info.field_name]
        unknown = [v for v in values if v not in valid]
        if unknown:
            raise ValueError(f"unknown {', '.join(map(repr, unknown))}; valid {info.field_name}: {', '.join(valid)}")
        if not values or len(set(values)) != len(values):
            raise ValueError(f"name at least one and each at most once of: {', '.join(valid)}")
        return values

    @model_validator(mode="after")
    def _fits(self) -> ExperimentCreate:
        """The budget holds a stage (and every method's trainings), the grid its limit, the seeds stay apart."""
        if self.total_episodes < self.stage_episodes:
            raise ValueError(
                f"total_episodes ({self.total_episodes}) is below one stage (stage_episodes={self.stage_episodes}): "
                "raise total_episodes or lower stage_episodes"
            )
        for method in self.methods:
            problem = RunSchedule.misfit(method, self.total_episodes, self.stage_episodes)
            if problem:
                raise ValueError(problem)
        limit = get_settings().experiment_max_runs
        if self.run_count > limit:
            raise ValueError(
                f"the grid holds {self.run_count} runs (scenarios x methods x algorithms x seeds), over the limit of "
                f"{limit} (LEARNINGFLOW_EXPERIMENT_MAX_RUNS): drop seeds or grid values"
            )
        self._resolve_budgets()
        self._eval_seeds_disjoint()
        return self

    def _resolve_budgets(self) -> None:
        """Given budgets: each within the run, distinct; the total is always one. None: the paper's 500, 1000, 2000
        below the total, and the total."""
        if self.budgets is None:
            paper = [b for b in DEFAULT_BUDGETS if self.stage_episodes <= b < self.total_episodes]
            self.budgets = [*paper, self.total_episodes]
            return
        wrong = [b for b in self.budgets if not self.stage_episodes <= b <= self.total_episodes]
        if wrong:
            raise ValueError(
                f"budgets {', '.join(map(str, wrong))} lie outside {self.stage_episodes}-{self.total_episodes} "
                "(a budget needs a checkpoint within it: at least one stage, at most total_episodes); drop them"
            )
        if len(set(self.budgets)) != len(self.budgets):
            raise ValueError("budgets must be distinct")
        self.budgets = sorted({*self.budgets, self.total_episodes})

    @property
    def run_count(self) -> int:
        return len(self.scenarios) * len(self.methods) * len(self.algorithms) * len(self.seeds)

    def eval_seed_ranges(self) -> list[tuple[str, str, int, int]]:
        """(scenario, density, first seed, last seed) of every evaluation cell of this experiment."""
        return seed_ranges(self.scenarios, self.eval_episodes, self.eval_seed)

    def validation_seed_ranges(self) -> list[tuple[str, str, int, int]]:
        """(scenario, density, first seed, last seed) of every validation cell (none when the latest checkpoint is
        the policy)."""
        if not self.selection.active:
            return []
        return seed_ranges(self.scenarios, self.selection.episodes, self.selection.seed)

    def _eval_seeds_disjoint(self) -> None:
        """A run with seed s and T stages trains (and ranks rewards) on seeds s ... s + 1000 T - 1; the validation
        seeds must be apart from both."""
        for scenario, density, lo, hi in self.validation_seed_ranges():
            for other_s, other_d, other_lo, other_hi in self.eval_seed_ranges():
                if lo <= other_hi and other_lo <= hi:
                    raise ValueError(
                        f"selection.seed: the validation seeds of {scenario}/{density} ({lo}-{hi}) overlap the "
                        f"evaluation seeds of {other_s}/{other_d} ({other_lo}-{other_hi}); move one of them"
                    )
        stages = -(-self.total_episodes // self.stage_episodes)
        for seed in self.seeds:
            last = seed + SEED_STRIDE * stages - 1
            for scenario, density, lo, hi in self.validation_seed_ranges():
                if lo <= last and seed <= hi:
                    raise ValueError(
                        f"selection.seed: the validation seeds of {scenario}/{density} ({lo}-{hi}) overlap the "
                        f"training seeds of seed {seed} ({seed}-{last}); move selection.seed above {last}"
                    )
            for scenario, density, lo, hi in self.eval_seed_ranges():
                if lo <= last and seed <= hi:
                    raise ValueError(
                        f"eval_seed: the evaluation seeds of {scenario}/{density} ({lo}-{hi}) overlap the training "
                        f"seeds of seed {seed} ({seed}-{last}); move eval_seed above {last} or pick other seeds"
                    )


class ExperimentAction(RequestBody):
    """Pause, resume or stop every living run of an experiment."""

    action: Literal["pause", "resume", "stop"]


# Every request body model of this module (the API tests check each is documented and rejects unknown keys).
PARTS = (RunQuery,)  # read from the query string, not a body


def request_models(namespace: dict, parts: tuple = ()) -> tuple[type[RequestBody], ...]:
    """The request bodies a module defines (every RequestBody subclass but the nested or query-string parts)."""
    return tuple(
        m
        for m in list(namespace.values())
        if isinstance(m, type) and issubclass(m, RequestBody) and m is not RequestBody and m not in parts
    )


REQUEST_MODELS = request_models(globals(), PARTS)
