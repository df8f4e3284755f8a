"""RunSchedule: stages, who plans them, reward revisions, eps, seeds and the stage fields a preset decides."""

from __future__ import annotations

import itertools

import pytest
from learningflow.rl.presets import PRESETS
from learningflow.rl.schedule import RunSchedule


def sched(method: str, stages: int, stage_episodes: int = 1, interval: int = 1000, **eps) -> RunSchedule:
    return RunSchedule(
        method=method,
        total_episodes=stages * stage_episodes,
        stage_episodes=stage_episodes,
        reward_interval=interval,
        eps=eps,
    )


def test_plans_and_fresh_policies_per_preset():
    assert [sched("vanilla", 4).plans_at(i) for i in range(4)] == [False] * 4
    assert [sched("learningflow", 4).plans_at(i) for i in range(4)] == [True] * 4
    ar0, ar5 = sched("autoreward_iter0", 3), sched("autoreward_iter5", 12)
    assert [ar0.plans_at(i) for i in range(3)] == [True, False, False]
    assert [ar5.plans_at(i) for i in range(12)] == [i % 2 == 0 for i in range(12)]
    assert [ar5.fresh_policy_at(i) for i in range(12)] == [i > 0 and i % 2 == 0 for i in range(12)]
    assert not any(sched("learningflow", 5).fresh_policy_at(i) for i in range(5))


def test_autoreward_trains_iterations_plus_one_times_as_evenly_as_stages_allow():
    # 20 stages (the experiments' 2,000 episodes) hold six trainings, not five of ceil(20 / 6) stages each.
    ar5 = sched("autoreward_iter5", 20)
    assert [i for i in range(20) if ar5.starts_training(i)] == [0, 4, 7, 10, 14, 17]
    for stages in range(6, 40):
        s = sched("autoreward_iter5", stages)
        starts = [i for i in range(stages) if s.starts_training(i)]
        lengths = [b - a for a, b in itertools.pairwise([*starts, stages])]
        assert len(starts) == 6 and max(lengths) - min(lengths) <= 1, (stages, starts)
        assert [s.training_of(i) for i in starts] == list(range(6))
    assert not any(sched("autoreward_iter0", 7).starts_training(i) for i in range(1, 7))


def test_stage_fields():
    lf = sched("learningflow", 4).stage_fields("dqn", 1, "ck")
    assert lf["eps"] == pytest.approx(0.24) and lf["pool"] == () and lf["checkpoint_in"] == "ck"
    assert lf["algo"].algorithm == "dqn"
    own = sched("learningflow", 4, start=0.5, decay=0.5, floor=0.2).stage_fields("ppo", 2, "ck")
    assert own["eps"] == pytest.approx(0.2)  # 0.5 * 0.5**2 = 0.125, held at the floor
    van = sched("vanilla", 4, start=0.5).stage_fields("ppo", 1, "ck")
    assert van["eps"] == 1.0 and van["pool"] == ("empty/random", "low/random", "medium/random", "high/random")
    assert sched("autoreward_iter5", 12).stage_fields("ppo", 2, "ck")["checkpoint_in"] is None


def test_reward_is_revised_every_reward_interval_episodes():
    # The paper: curriculum every N_C=100 episodes (a stage), reward every N_R=1000.
    lf = sched("learningflow", 25, 100, 1000)
    assert [i for i in range(25) if lf.reward_due(i)] == [0, 10, 20]
    # An interval that is no multiple of the stage: the first stage starting at or after each multiple.
    assert [i for i in range(10) if sched("learningflow", 10, 30, 100).reward_due(i)] == [0, 4, 7]
    assert all(sched("learningflow", 5, 20, 10).reward_due(i) for i in range(5))  # shorter than a stage
    ar5 = sched("autoreward_iter5", 12, 1, 1000)  # at each training start, whatever the interval
    assert [i for i in range(12) if ar5.reward_due(i)] == [0, 2, 4, 6, 8, 10]
    assert not any(sched("vanilla", 4, 1, 1).reward_due(i) for i in range(4))


def test_next_revision_is_the_next_stage_that_revises():
    for method in PRESETS:
        for stages, stage_episodes, interval in itertools.product((1, 7, 25), (1, 3, 30, 100), (1, 7, 100, 1000)):
            if RunSchedule.misfit(method, stages * stage_episodes, stage_episodes):
                continue
            s = sched(method, stages, stage_episodes, interval)
            for i in range(stages):
                later = (j for j in range(i + 1, stages) if s.reward_due(j))
                assert s.next_revision(i) == next(later, None), (method, i, stages, stage_episodes, interval)


def test_stage_lengths_cover_the_budget_and_the_last_stage_may_be_short():
    s = RunSchedule(total_episodes=250, stage_episodes=100)
    assert s.total_stages == 3
    assert [s.stage_length(i) for i in range(4)] == [100, 100, 50, 0]
    assert sum(s.stage_length(i) for i in range(s.total_stages)) == 250
    assert s.view(2) == {"total_stages": 3, "current_stage_episodes": 50}
    assert s.view(3)["current_stage_episodes"] == 50  # a finished run shows its last stage


def test_one_seed_per_stage():
    s = RunSchedule()
    assert [s.stage_seed(7, i) for i in range(3)] == [7, 1007, 2007]


def test_a_budget_that_cannot_be_scheduled_says_why():
    assert RunSchedule.misfit("learningflow", 10, 20) == "stage_episodes must not exceed total_episodes"
    assert "autoreward_iter5 needs at least 6 stages" in RunSchedule.misfit("autoreward_iter5", 4, 1)
    with pytest.raises(ValueError, match="needs at least 6 stages"):
        RunSchedule(method="autoreward_iter5", total_episodes=4, stage_episodes=1)


def test_defaults_are_the_papers_intervals():
    from learningflow.schemas import RunCreate

    data = RunCreate()
    assert (data.total_episodes, data.stage_episodes, data.reward_interval) == (1000, 100, 1000)
    assert RunSchedule.of(data) == RunSchedule()
