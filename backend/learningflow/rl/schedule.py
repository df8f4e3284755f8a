"""A run's schedule: its episode budget cut into stages, which stages the agents plan, when the reward is
revised, each stage's eps and seed. The one home of this arithmetic (schemas, runs, views and the pages
read it from here).

Defaults, the same everywhere (API, `learningflow train`, `learningflow remote start`, the dashboard form):
a stage is the paper's curriculum interval N_C = 100 episodes and the reward is revised every N_R = 1000
episodes. Only the demo run of `learningflow run` is shorter (stages of 20, reward every 40 episodes), so
both kinds of planning round show up within minutes on a laptop.
"""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field, model_validator

from learningflow.rl.curriculum import target_mix
from learningflow.rl.presets import MethodPreset, get_preset
from learningflow.rl.settings import AlgoSettings, EpsSchedule

STAGE_EPISODES = 100  # the paper's N_C: episodes per stage (the curriculum is re-planned every stage)
REWARD_INTERVAL = 1000  # the paper's N_R: episodes between reward revisions
TOTAL_EPISODES = 1000  # a run's default budget
DEMO_TOTAL_EPISODES = 60  # the demo run of `learningflow run`: three short stages ...
DEMO_STAGE_EPISODES = 20
DEMO_REWARD_INTERVAL = 40  # ... and a reward revision at the third, so both kinds of round show up
SEED_STRIDE = 1000  # stage i of a run with seed s trains (and ranks its reward candidates) with seed s + 1000 i


class RunSchedule(BaseModel):
    """The schedule of one run, built from its stored fields (`RunSchedule.of(run)`)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    method: str = "learningflow"
    total_episodes: int = Field(TOTAL_EPISODES, ge=1)
    stage_episodes: int = Field(STAGE_EPISODES, ge=1)
    reward_interval: int = Field(REWARD_INTERVAL, ge=1)
    eps: EpsSchedule = Field(default_factory=EpsSchedule)

    @classmethod
    def of(cls, run) -> RunSchedule:
        """The schedule of anything with a run's fields (a stored Run, a RunCreate)."""
        return cls(
            method=run.method,
            total_episodes=run.total_episodes,
            stage_episodes=run.stage_episodes,
            reward_interval=run.reward_interval,
            eps=EpsSchedule.model_validate(run.eps_schedule or {}),
        )

    @model_validator(mode="after")
    def _fits(self) -> RunSchedule:
        problem = self.misfit(self.method, self.total_episodes, self.stage_episodes)
        if problem:
            raise ValueError(problem)
        return self

    @staticmethod
    def misfit(method: str, total_episodes: int, stage_episodes: int) -> str:
        """Why this budget cannot be scheduled ("" when it can): stages longer than the budget, or fewer
        stages than the method's trainings."""
        if stage_episodes > total_episodes:
            return "stage_episodes must not exceed total_episodes"
        trainings, stages = get_preset(method).trainings(), -(-total_episodes // stage_episodes)
        if trainings > stages:
            return (
                f"{method} needs at least {trainings} stages (one per training), got {stages}; "
                "raise total_episodes or lower stage_episodes"
            )
        return ""

    @property
    def preset(self) -> MethodPreset:
        return get_preset(self.method)

    @property
    def total_stages(self) -> int:
        return -(-self.total_episodes // self.stage_episodes)  # ceiling division: the last stage may be shorter

    def first_episode(self, stage_index: int) -> int:
        return stage_index * self.stage_episodes

    def stage_length(self, stage_index: int) -> int:
        """Episodes of stage i: stage_episodes, or what is left of the budget at the last stage."""
        return max(0, min(self.stage_episodes, self.total_episodes - self.first_episode(stage_index)))

    def stage_seed(self, run_seed: int, stage_index: int) -> int:
        """The seed of stage i's training and of its reward candidates' short evaluation."""
        return run_seed + SEED_STRIDE * stage_index

    def training_of(self, stage_index: int) -> int:
        """Which whole training a stage belongs to: AutoReward splits the stages into iterations + 1 trainings
        as evenly as whole stages allow (training k starts at stage ceil(k * stages / trainings)); the others
        train once."""
        return stage_index * self.preset.trainings() // self.total_stages

    def training_start(self, training: int) -> int:
        """The first stage of a training (the inverse of `training_of`: ceil(k * stages / trainings))."""
        return -(-training * self.total_stages // self.preset.trainings())

    def starts_training(self, stage_index: int) -> bool:
        return stage_index == self.training_start(self.training_of(stage_index))

    def plans_at(self, stage_index: int) -> bool:
        """Whether the agents (and a reviewer) decide this stage."""
        if not self.preset.agents:
            return False
        return self.preset.reward_iterations is None or self.starts_training(stage_index)

    def reward_due(self, stage_index: int) -> bool:
        """Whether this stage's planning round writes a new reward program (else the active one stays).

        AutoReward revises it at the start of every training; the others at the first stage that starts at
        or after each multiple of `reward_interval` episodes.
        """
        if not self.plans_at(stage_index):
            return False
        if self.preset.reward_iterations is not None or stage_index == 0:
            return True
        start, previous_start = self.first_episode(stage_index), self.first_episode(stage_index - 1)
        return start // self.reward_interval > previous_start // self.reward_interval  # a multiple of N_R crossed

    def next_revision(self, stage_index: int) -> int | None:
        """The first stage after `stage_index` that revises the reward, or None (computed, not searched)."""
        if not self.preset.agents:
            return None
        if self.preset.reward_iterations is not None:  # the next training start
            after = self.training_start(self.training_of(stage_index) + 1)
        else:  # the first stage starting at or after the next multiple of N_R: ceil(m * N_R / N_C)
            multiple = self.first_episode(stage_index) // self.reward_interval + 1
            after = max(stage_index + 1, -(-multiple * self.reward_interval // self.stage_episodes))
        return after if after < self.total_stages else None

    def fresh_policy_at(self, stage_index: int) -> bool:
        """AutoReward starts every training after the first from a fresh policy."""
        return self.preset.reward_iterations is not None and stage_index > 0 and self.starts_training(stage_index)

    def eps_at(self, stage_index: int) -> float:
        """eps of a stage: the run's schedule, or 1 (every episode a random target-mix cell) for a preset
        without a curriculum."""
        return self.eps.at(stage_index) if self.preset.curriculum else 1.0

    def stage_fields(self, algorithm: str, stage_index: int, checkpoint_in) -> dict:
        """The StageSpec fields the method decides: eps, random-pick pool, learner, starting checkpoint."""
        return {
            "eps": self.eps_at(stage_index),
            "pool": () if self.preset.curriculum else tuple(c.key for c in target_mix()),
            "algo": AlgoSettings(algorithm=algorithm),
            "checkpoint_in": None if self.fresh_policy_at(stage_index) else checkpoint_in,
        }

    def view(self, stages_done: int) -> dict:
        """What the pages and the API show of the schedule at this point of the run."""
        return {
            "total_stages": self.total_stages,
            "current_stage_episodes": self.stage_length(min(stages_done, self.total_stages - 1)),
        }
