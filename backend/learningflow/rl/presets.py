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

from learningflow.sim.scenarios import PAPER_SCENARIOS


class MethodPreset(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    name: str
    label: str  # as in the paper's tables
    agents: bool  # the agent team proposes stages (else the manual reward, no review)
    with_analysis: bool = True
    curriculum: bool = True  # False: the target task mix, eps = 1
    reward_iterations: int | None = None  # AutoReward: whole trainings after the first

    def trainings(self) -> int:
        """Whole trainings the budget is split into (AutoReward: iterations + 1, from a fresh policy each)."""
        return 1 if self.reward_iterations is None else self.reward_iterations + 1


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


class GridPreset(BaseModel):
    """One of the paper's tables as an experiment grid: which methods, learners and scenarios it compares."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    name: str
    label: str
    methods: tuple[str, ...]
    algorithms: tuple[str, ...]
    scenarios: tuple[str, ...] = PAPER_SCENARIOS


GRID_PRESETS: dict[str, GridPreset] = {
    g.name: g
    for g in (
        GridPreset(name="table1", label="Table I: the compared methods with PPO", methods=METHODS, algorithms=("ppo",)),
        GridPreset(
            name="table2",
            label="Table II: DQN and SAC, each with and without LearningFlow",
            methods=("vanilla", "learningflow"),
            algorithms=("dqn", "sac"),
        ),
    )
}
BASELINE_METHOD = "vanilla"  # what every method of an experiment is compared against (paired by seed)
