"""The paper's compared methods as run presets: who plans which stage, on which cells, from which policy.

- vanilla: manual reward, trained on the target task mix (every density, random motion); no agents.
- learningflow: the agent team plans every stage (curriculum every N_C episodes = one stage), revises the
  reward every N_R episodes (`reward_interval`), eps-greedy curriculum.
- learningflow_no_analysis: as learningflow without the two analysis agents.
- autoreward_iter{0,5}: the budget is split into iterations+1 whole trainings on the target mix,
  each from a fresh policy; the agents revise the reward only at the start of a training.
"""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict

from learningflow.rl.curriculum import target_mix
from learningflow.rl.settings import AlgoSettings, EpsSchedule


class MethodPreset(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    name: str
    label: str  # as in the paper's tables
    agents: bool  # the agent team proposes stages (else the manual reward, no review)
    with_analysis: bool = True
    curriculum: bool = True  # False: the target task mix, eps = 1
    reward_iterations: int | None = None  # AutoReward: whole trainings after the first

    def trainings(self, total_stages: int) -> int:
        return 1 if self.reward_iterations is None else self.reward_iterations + 1

    def stages_per_training(self, total_stages: int) -> int:
        return -(-total_stages // self.trainings(total_stages))

    def starts_training(self, stage_index: int, total_stages: int) -> bool:
        return stage_index % self.stages_per_training(total_stages) == 0

    def plans_at(self, stage_index: int, total_stages: int) -> bool:
        """Whether the agents (and a reviewer) decide this stage."""
        if not self.agents:
            return False
        return self.reward_iterations is None or self.starts_training(stage_index, total_stages)

    def revises_reward_at(self, stage_index: int, total_stages: int, stage_episodes: int, reward_interval: int) -> bool:
        """Whether this stage's planning round writes a new reward program (else the active one stays).

        AutoReward revises it at the start of every training; the others at the first stage that starts at
        or after each multiple of `reward_interval` episodes (stage i starts at episode i * stage_episodes).
        """
        if not self.plans_at(stage_index, total_stages):
            return False
        if self.reward_iterations is not None or stage_index == 0:
            return True
        start, previous_start = stage_index * stage_episodes, (stage_index - 1) * stage_episodes
        return start // reward_interval > previous_start // reward_interval  # a multiple of N_R was crossed

    def next_reward_revision(
        self, stage_index: int, total_stages: int, stage_episodes: int, reward_interval: int
    ) -> int | None:
        """The first stage after `stage_index` that revises the reward, or None (computed, not searched)."""
        if not self.agents:
            return None
        if self.reward_iterations is not None:  # the next training start
            per = self.stages_per_training(total_stages)
            after = (stage_index // per + 1) * per
        else:  # the first stage starting at or after the next multiple of N_R: ceil(m * N_R / N_C)
            multiple = (stage_index * stage_episodes) // reward_interval + 1
            after = max(stage_index + 1, -(-multiple * reward_interval // stage_episodes))
        return after if after < total_stages else None

    def fresh_policy_at(self, stage_index: int, total_stages: int) -> bool:
        """AutoReward starts every training after the first from a fresh policy."""
        return (
            self.reward_iterations is not None and stage_index > 0 and self.starts_training(stage_index, total_stages)
        )

    def check_budget(self, total_stages: int) -> None:
        if self.trainings(total_stages) > total_stages:
            raise ValueError(
                f"{self.name} needs at least {self.trainings(total_stages)} stages (one per training), got "
                f"{total_stages}; raise total_episodes or lower stage_episodes"
            )


PRESETS: dict[str, MethodPreset] = {
    p.name: p
    for p in (
        MethodPreset(name="vanilla", label="Vanilla", agents=False, curriculum=False),
        MethodPreset(name="learningflow", label="LearningFlow", agents=True),
        MethodPreset(name="learningflow_no_analysis", label="LearningFlow (w/o AP)", agents=True, with_analysis=False),
        MethodPreset(
            name="autoreward_iter0", label="AutoReward (iter=0)", agents=True, curriculum=False, reward_iterations=0
        ),
        MethodPreset(
            name="autoreward_iter5", label="AutoReward (iter=5)", agents=True, curriculum=False, reward_iterations=5
        ),
    )
}
METHODS: tuple[str, ...] = tuple(PRESETS)


def get_preset(name: str) -> MethodPreset:
    try:
        return PRESETS[name]
    except KeyError:
        raise ValueError(f"unknown method {name!r}; valid methods: {', '.join(PRESETS)}") from None


def stage_eps(method: str, stage_index: int, schedule: EpsSchedule | dict) -> float:
    """eps of a stage: the run's schedule (a stored dict is validated), or 1 (every episode a random
    target-mix cell) for a preset without a curriculum."""
    if not get_preset(method).curriculum:
        return 1.0
    return EpsSchedule.model_validate(schedule).at(stage_index)


def stage_kwargs(
    method: str, algorithm: str, stage_index: int, total_stages: int, checkpoint_in, schedule: EpsSchedule | dict
) -> dict:
    """The StageSpec fields a preset decides: eps, random-pick pool, learner, starting checkpoint."""
    preset = get_preset(method)
    fresh = preset.fresh_policy_at(stage_index, total_stages)
    return {
        "eps": stage_eps(method, stage_index, schedule),
        "pool": () if preset.curriculum else tuple(c.key for c in target_mix()),
        "algo": AlgoSettings(algorithm=algorithm),
        "checkpoint_in": None if fresh else checkpoint_in,
    }


def fixed_draft(preset: MethodPreset, ctx):
    """The proposal of a stage the agents do not plan: the active reward on the target task mix."""
    from learningflow.agents.team import ProposalDraft

    why = (
        "vanilla preset: the manual reward on the target task mix, no agents"
        if not preset.agents
        else f"{preset.label}: the reward stays fixed within a training; target task mix"
    )
    return ProposalDraft(
        cell="high/random",
        curriculum_analysis="",
        curriculum_rationale=why + " (every density, random motion; each episode picks one at random).",
        reward_analysis="",
        reward_code=ctx.active_reward_code,
        calls=[],
    )
