"""The rule-based team's curriculum: given this memory, this decision, with this rationale."""

from __future__ import annotations

import pytest
from learningflow.agents.curriculum_rules import (
    MASTERED_AT,
    PROGRESSION,
    REHEARSAL_FLOOR,
    REHEARSAL_SHARE,
    TARGET_MIX,
    evidence,
    plan_curriculum,
    wilson_lower,
)
from learningflow.agents.memory import Memory, summarize_stage
from learningflow.agents.offline import OfflineTeam
from learningflow.agents.team import PlanningContext, plan_proposal
from learningflow.sim.scenarios import default_reward_code


def stage(index: int, cell: str, played: dict[str, tuple[int, int, int]]):
    """A stage trained on `cell` whose episodes were played as {cell: (successes, collisions, timeouts)}."""
    episodes = [
        {"outcome": outcome, "ret": 0.0, "components": {}, "cell": c}
        for c, counts in played.items()
        for outcome, n in zip(("success", "collision", "timeout"), counts, strict=True)
        for _ in range(n)
    ]
    return summarize_stage(index, cell, episodes)


def memory(*stages) -> Memory:
    return Memory(scenario="merging", stages=list(stages))


def test_wilson_bound_asks_more_of_few_episodes():
    assert wilson_lower(0, 0) == 0.0
    assert wilson_lower(9, 10) < wilson_lower(90, 100) < 0.9  # the same 90%, more sure with more episodes
    # by hand, z = 1.2816: (0.9 + z^2/200 - z sqrt(0.0009 + z^2/40000)) / (1 + z^2/100) = 0.8549
    assert wilson_lower(90, 100) == pytest.approx(0.8549, abs=1e-3)
    assert wilson_lower(4, 4) < MASTERED_AT <= wilson_lower(20, 20)  # four straight successes are not enough


def test_a_new_policy_starts_on_the_easiest_cell_and_rehearses_the_target_mix():
    plan = plan_curriculum(memory())
    assert (plan.verdict, plan.cell) == ("start", "empty/normal")
    assert plan.rehearsal.cells == tuple(TARGET_MIX) and plan.rehearsal.share == REHEARSAL_SHARE
    assert plan.rehearsal.weights == ()  # nothing played yet: every cell has all to learn, a uniform rehearsal
    assert "start on the easiest cell" in plan.lines[0] and "Rehearsal: 50%" in plan.lines[-1]


def test_the_rehearsal_is_weighted_by_what_is_left_to_learn_on_each_cell():
    played = {"low/normal": (30, 10, 0), "empty/random": (40, 0, 0), "high/random": (5, 15, 0), "low/random": (6, 4, 0)}
    m = memory(stage(0, "low/normal", played))
    plan, ev = plan_curriculum(m), evidence(m.stages)
    assert (plan.verdict, plan.cell) == ("hold", "low/normal")
    weight = dict(zip(plan.rehearsal.cells, plan.rehearsal.weights, strict=True))
    assert weight["empty/random"] == REHEARSAL_FLOOR  # mastered: only the floor, still replayed
    assert weight["high/random"] == pytest.approx(1 - ev["high/random"].lower, abs=1e-3)
    assert weight["medium/random"] == 1.0  # unplayed: the most there is to learn
    assert weight["empty/random"] < weight["low/random"] < weight["high/random"] < weight["medium/random"]
    assert plan.rehearsal.share == REHEARSAL_SHARE
    share = dict(zip(plan.rehearsal.cells, plan.rehearsal.probabilities(), strict=True))
    assert f"high/random {100 * share['high/random']:.0f}%" in plan.lines[-1]
    assert "weighted by 1 - its success lower bound, at least 0.1, unplayed 1" in plan.lines[-1]


def test_evidence_pools_every_cell_played_over_the_window():
    m = memory(
        stage(0, "empty/normal", {"empty/normal": (10, 10, 0)}),  # outside the window of 3
        stage(1, "empty/normal", {"empty/normal": (40, 10, 0), "high/random": (1, 4, 0)}),
        stage(2, "empty/normal", {"empty/normal": (45, 5, 0)}),
        stage(3, "empty/normal", {"empty/normal": (50, 0, 0), "high/random": (2, 3, 0)}),
    )
    ev = evidence(m.stages)
    assert ev["empty/normal"].episodes == 150 and ev["empty/normal"].success == pytest.approx(135 / 150)
    assert ev["high/random"].episodes == 10 and ev["high/random"].collision == pytest.approx(0.7)


def test_a_mastered_cell_advances_along_the_path():
    plan = plan_curriculum(memory(stage(0, "empty/normal", {"empty/normal": (95, 5, 0)})))
    assert (plan.verdict, plan.cell) == ("advance", "low/random")
    assert any("empty/normal is mastered (success lower bound" in line for line in plan.lines)
    assert "empty/normal" in plan.rehearsal.cells  # mastered most recently: rehearsed beside the target mix


def test_one_good_stage_of_few_episodes_does_not_count_as_mastered():
    plan = plan_curriculum(memory(stage(0, "low/random", {"low/random": (4, 0, 0)})))
    assert (plan.verdict, plan.cell) == ("hold", "low/random")
    assert any("not mastered yet (success lower bound 71% < 75%)" in line for line in plan.lines)


def test_cells_the_rehearsal_already_proved_are_skipped():
    played = {"empty/normal": (90, 5, 0), "low/random": (40, 0, 0), "medium/random": (3, 7, 0)}
    plan = plan_curriculum(memory(stage(0, "empty/normal", played)))
    assert (plan.verdict, plan.cell) == ("advance", "medium/random")
    assert "Skipped as already mastered: low/random." in plan.lines


def test_collisions_dominating_step_back():
    plan = plan_curriculum(memory(stage(0, "medium/random", {"medium/random": (20, 70, 10)})))
    assert (plan.verdict, plan.cell) == ("step_back", "low/random")
    assert any("below 30% with collisions dominating: step back to low/random" in line for line in plan.lines)


def test_rising_collisions_on_the_same_cell_step_back():
    m = memory(
        stage(0, "medium/random", {"medium/random": (70, 20, 10)}),
        stage(1, "medium/random", {"medium/random": (55, 35, 10)}),
    )
    plan = plan_curriculum(m)
    assert (plan.verdict, plan.cell) == ("step_back", "low/random")
    assert any("Collisions on medium/random rose from 20% to 35%" in line for line in plan.lines)
    steady = memory(
        stage(0, "medium/random", {"medium/random": (70, 20, 10)}),
        stage(1, "medium/random", {"medium/random": (65, 25, 10)}),  # +5 points: below the rise that counts
    )
    assert plan_curriculum(steady).verdict == "hold"


def test_once_the_path_is_done_the_weakest_target_cell_is_trained():
    played = {"high/random": (95, 5, 0), "medium/random": (12, 8, 0), "low/random": (20, 0, 0)}
    plan = plan_curriculum(memory(stage(0, "high/random", played)))
    assert (plan.verdict, plan.cell) == ("review", "empty/random")  # unplayed counts as 0; ties go to the harder
    played["empty/random"] = (20, 0, 0)
    plan = plan_curriculum(memory(stage(0, "high/random", played)))
    assert (plan.verdict, plan.cell) == ("review", "medium/random")
    assert "high/random" in plan.rehearsal.cells and "medium/random" not in plan.rehearsal.cells
    assert any("The path is done (high/random mastered)" in line for line in plan.lines)


def test_the_path_is_density_first_and_trains_the_target_task_after_its_first_cell():
    assert PROGRESSION[0] == "empty/normal" and PROGRESSION[-1] == "high/random"
    densities = [c.split("/")[0] for c in PROGRESSION]
    assert densities == sorted(densities, key=["empty", "low", "medium", "high"].index)
    assert set(PROGRESSION[1:]) <= set(TARGET_MIX)  # every cell after the easiest is a cell of the final task


def test_the_offline_team_proposes_the_plan_with_its_rehearsal_and_says_why():
    m = memory(stage(0, "empty/normal", {"empty/normal": (95, 5, 0)}))
    ctx = PlanningContext(
        scenario="merging",
        stage_index=1,
        total_stages=5,
        memory=m,
        active_reward_code=default_reward_code("merging"),
        eps=0.2,
        dry_run=False,
        reward_due=False,
    )
    draft = plan_proposal(ctx, OfflineTeam())
    assert draft.cell == "low/random" and draft.rehearsal["share"] == REHEARSAL_SHARE
    assert set(draft.rehearsal["cells"]) == {*TARGET_MIX, "empty/normal"} - {"low/random"}  # not its own cell
    weights = dict(zip(draft.rehearsal["cells"], draft.rehearsal["weights"], strict=True))
    assert weights["empty/normal"] < weights["high/random"] == 1.0  # mastered vs unplayed
    assert "Advance to low/random" in draft.curriculum_rationale
    assert "empty/normal is mastered" in draft.curriculum_analysis


def test_a_stage_that_masters_its_cell_advances_even_if_older_stages_drag_the_window_down():
    m = memory(
        stage(0, "empty/normal", {"empty/normal": (40, 60, 0)}),
        stage(1, "empty/normal", {"empty/normal": (95, 5, 0)}),
    )
    assert evidence(m.stages)["empty/normal"].lower < MASTERED_AT  # pooled: 67% of 200
    assert (plan_curriculum(m).verdict, plan_curriculum(m).cell) == ("advance", "low/random")


def test_a_plateau_moves_on_after_three_stages_without_gain():
    flat = [stage(i, "medium/random", {"medium/random": (60 + i, 10, 30 - i)}) for i in range(3)]
    plan = plan_curriculum(memory(*flat))
    assert (plan.verdict, plan.cell) == ("advance", "high/random")
    assert any("medium/random has plateaued: success 60% -> 62% over its last 3 stages" in line for line in plan.lines)
    rising = [stage(i, "medium/random", {"medium/random": (50 + 10 * i, 25 - 5 * i, 25 - 5 * i)}) for i in range(3)]
    assert plan_curriculum(memory(*rising)).verdict == "hold"  # still improving: more of it helps


def test_collisions_persisting_on_a_cell_step_back_instead_of_moving_on():
    # the stuck policy of merging_hard seed 1: medium/random at 49-63% success, the rest collisions, stage after stage
    stuck = [stage(i, "medium/random", {"medium/random": (s, 100 - s, 0)}) for i, s in enumerate((49, 52, 63))]
    plan = plan_curriculum(memory(*stuck))
    assert (plan.verdict, plan.cell) == ("step_back", "low/random")
    assert any(
        "Collisions on medium/random stayed above 30% on each of its last 3 stages (51%, 48%, 37%)" in line
        and "step back to low/random" in line
        for line in plan.lines
    )
    assert plan_curriculum(memory(*stuck[:2])).verdict == "hold"  # two stages are not yet a window
    dipped = [*stuck[:2], stage(2, "medium/random", {"medium/random": (72, 28, 0)})]
    assert plan_curriculum(memory(*dipped)).verdict == "hold"  # one stage at or below 30% breaks the run
    mixed = [stage(0, "low/random", {"low/random": (40, 60, 0)}), *stuck[1:]]
    assert plan_curriculum(memory(*mixed)).verdict == "hold"  # the window's stages must all have trained the cell


def test_no_second_step_back_in_a_row():
    m = memory(
        stage(0, "medium/random", {"medium/random": (20, 80, 0)}),  # stepped back to low/random after this
        stage(1, "low/random", {"low/random": (20, 80, 0)}),
    )
    plan = plan_curriculum(m)
    assert (plan.verdict, plan.cell) == ("hold", "low/random")
    assert any("no second step back in a row" in line for line in plan.lines)


def test_no_second_step_back_in_a_row_once_the_path_is_done_but_a_review_pick_is_no_step_back():
    done = stage(0, "high/random", {"high/random": (95, 5, 0), "low/random": (20, 0, 0), "empty/random": (20, 0, 0)})
    crashing = stage(1, "high/random", {"high/random": (40, 55, 5)})  # collisions 5% -> 55%
    assert (plan_curriculum(memory(done, crashing)).verdict, plan_curriculum(memory(done, crashing)).cell) == (
        "step_back",
        "medium/random",
    )
    failing_behind = stage(2, "medium/random", {"medium/random": (20, 80, 0)})
    plan = plan_curriculum(memory(done, crashing, failing_behind))
    assert (plan.verdict, plan.cell) == ("review", "medium/random")  # the weakest target cell, not low/random
    assert any("step back to low/random, but the last stage stepped back already" in line for line in plan.lines)
    # the review picked medium/random (the weakest target cell): a move down the path, but not a step back
    assert plan_curriculum(memory(done)).verdict == "review" and plan_curriculum(memory(done)).cell == "medium/random"
    failing_after_review = stage(1, "medium/random", {"medium/random": (20, 80, 0)})
    plan = plan_curriculum(memory(done, failing_after_review))
    assert (plan.verdict, plan.cell) == ("step_back", "low/random")


def test_review_repicks_the_weakest_target_cell_every_stage():
    mastered_final = stage(0, "high/random", {"high/random": (95, 5, 0), "low/random": (20, 0, 0)})
    weak_medium = stage(1, "medium/random", {"medium/random": (30, 20, 0), "empty/random": (20, 0, 0)})
    plan = plan_curriculum(memory(mastered_final, weak_medium))
    assert (plan.verdict, plan.cell) == ("review", "medium/random")  # still the weakest: not held, re-picked


def test_a_handful_of_episodes_never_masters_a_cell():
    # five eps-picked successes on high/random: a high rate, too few episodes
    plan = plan_curriculum(memory(stage(0, "medium/random", {"medium/random": (95, 5, 0), "high/random": (5, 0, 0)})))
    assert (plan.verdict, plan.cell) == ("advance", "high/random")  # not "review": the path is not done


def test_an_off_path_cell_leads_to_its_densitys_first_path_cell():
    plan = plan_curriculum(memory(stage(0, "low/aggressive", {"low/aggressive": (95, 5, 0)})))
    assert (plan.verdict, plan.cell) == ("advance", "low/random")
    plan = plan_curriculum(memory(stage(0, "high/normal", {"high/normal": (95, 5, 0)})))
    assert (plan.verdict, plan.cell) == ("advance", "high/random")  # not "the path is done"
    plan = plan_curriculum(memory(stage(0, "medium/defensive", {"medium/defensive": (10, 90, 0)})))
    assert (plan.verdict, plan.cell) == ("step_back", "low/random")


def test_a_reviewer_asks_easier_or_harder_from_any_cell():
    from learningflow.agents.offline import requested_cell

    m = memory(stage(0, "medium/defensive", {"medium/defensive": (50, 50, 0)}))
    assert (requested_cell(m, "easier"), requested_cell(m, "harder")) == ("low/random", "medium/random")
    top = memory(stage(0, "high/random", {"high/random": (50, 50, 0)}))
    assert requested_cell(top, "harder") == "high/random" and requested_cell(top, "same") == "high/random"
