"""Request bodies of experiments: a grid of runs over scenarios, methods, learners and seeds, and its controls."""

from __future__ import annotations

import itertools
from typing import Literal

from pydantic import Field, ValidationError, ValidationInfo, field_validator, model_validator

from learningflow.rl.envs import NEnvs, default_n_envs
from learningflow.rl.evaluation import CELL_SEED_STRIDE, EVAL_SEED_BASE, seed_ranges
from learningflow.rl.presets import GRID_PRESETS, METHODS, get_preset
from learningflow.rl.schedule import REWARD_INTERVAL, SEED_STRIDE, STAGE_EPISODES, TOTAL_EPISODES, RunSchedule
from learningflow.rl.selection import Selection
from learningflow.rl.settings import ALGORITHMS
from learningflow.schemas.requests import AgentTeam, RequestBody, RunCreate, request_models
from learningflow.settings import get_settings
from learningflow.sim.scenarios import PAPER_SCENARIOS, SCENARIOS
from learningflow.store.models import ApprovalMode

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
    n_envs: NEnvs = Field(default_factory=default_n_envs)

    @field_validator("selection", mode="before")
    @classmethod
    def _selection_defaults(cls, value):
        """A partial selection keeps the experiments' K for what it leaves out (Selection's own default, 1,
        would switch the choice off), so `{"episodes": 25}` only changes the validation episodes."""
        return {"last": EXPERIMENT_SELECT_LAST, **value} if isinstance(value, dict) else value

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
        self.run_requests()  # the experiment is valid only if every run of its grid is: nothing fails once accepted
        return self

    @property
    def title(self) -> str:
        """The experiment's name, or one saying its grid when none was given."""
        return self.name or f"{self.preset or 'experiment'}: {len(self.seeds)} seeds x {self.total_episodes} episodes"

    def run_requests(self) -> list[RunCreate]:
        """Every run of the grid, scenario-major, as ordinary run requests; a ValueError names the first run its
        own rules refuse (its validation seeds apart from its training seeds, say)."""
        grid = itertools.product(self.scenarios, self.methods, self.algorithms, self.seeds)
        return [self._run_request(*key) for key in grid]

    def _run_request(self, scenario: str, method: str, algorithm: str, seed: int) -> RunCreate:
        manual = self.review == "manual" and get_preset(method).agents
        try:
            return RunCreate(
                name=f"{self.title} · {scenario} {method} {algorithm} seed {seed}"[:200],
                scenario=scenario,
                method=method,
                algorithm=algorithm,
                seed=seed,
                total_episodes=self.total_episodes,
                stage_episodes=self.stage_episodes,
                reward_interval=self.reward_interval,
                agent_team=self.agent_team,
                selection=self.selection,
                reward_candidates=self.reward_candidates,
                rank_episodes=self.rank_episodes,
                n_envs=self.n_envs,
                approval_mode=ApprovalMode.manual if manual else "auto",
            )
        except ValidationError as exc:
            why = "; ".join(e["msg"].removeprefix("Value error, ") for e in exc.errors())
            raise ValueError(f"the run {scenario} {method} {algorithm} seed {seed} would be refused: {why}") from None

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
        """A run with seed s and T stages trains (and ranks rewards) on seeds s ... s + 1000 T - 1; the evaluation
        seeds must be apart from them and from the validation seeds (which each run keeps apart from its own
        training seeds, `run_requests`)."""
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

REQUEST_MODELS = request_models(globals())
