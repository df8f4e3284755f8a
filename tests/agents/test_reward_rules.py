"""The rule-based team's reward revision: given the stages under the active reward, these weights, this finding."""

from __future__ import annotations

import pytest
from learningflow.agents.coefficients import read_coefficients
from learningflow.agents.memory import Memory, RewardVersion, summarize_stage
from learningflow.agents.offline import (
    ANTI_CORRELATION,
    AUTO_CAPS,
    BASE_COEFFICIENTS,
    STEP,
    TIMEOUT_SHARE,
    reward_plan,
)
from learningflow.agents.steering import Steering
from learningflow.reward import code_hash
from learningflow.sim.scenarios import default_reward_code

ACTIVE = default_reward_code("merging")


def stage_under_active(
    outcomes: list[str], components: list[dict[str, float]] | None = None, index: int = 0, cell: str = "low/normal"
):
    """A stage trained under the manual reward, one episode per outcome with its component sums."""
    comps = components or [{} for _ in outcomes]
    episodes = [{"outcome": o, "ret": 0.0, "components": c, "cell": cell} for o, c in zip(outcomes, comps, strict=True)]
    return summarize_stage(index, cell, episodes, code_hash(ACTIVE))


def plan(*stages, steering: Steering | None = None):
    return reward_plan(Memory(scenario="merging", stages=list(stages)), "merging", ACTIVE, steering or Steering())


def test_the_manual_reward_reads_as_the_base_weights():
    assert read_coefficients(ACTIVE, "merging") == BASE_COEFFICIENTS


def test_no_stage_under_the_active_reward_changes_only_the_success_dominance_and_the_timeout_price():
    p = plan()
    assert p.coefficients["collision"] == BASE_COEFFICIENTS["collision"]
    assert p.coefficients["success"] == 15.0  # 0.02 * 350 + 0.1 * 30 = 10 >= 10: raised to 1.5 x the shaping bound
    assert any("Success reward raised to 15.0" in f for f in p.findings)


def test_before_any_stage_a_timeout_costs_as_much_as_a_collision():
    p = plan()
    assert p.coefficients["timeout"] == BASE_COEFFICIENTS["collision"]
    assert any(
        "Timeout penalty 5 -> 10: no episode with traffic has said yet which failure dominates" in f for f in p.findings
    )


def test_timeouts_dominating_traffic_keep_the_timeout_as_dear_as_a_collision():
    p = plan(stage_under_active(["timeout"] * 2 + ["collision"] + ["success"] * 7))
    assert p.coefficients["timeout"] == p.coefficients["collision"] == BASE_COEFFICIENTS["collision"]
    words = "timeouts dominate the traffic cells' episodes under the active reward (2 against 1 collisions)"
    assert any(words in f for f in p.findings)


def test_collisions_dominating_traffic_make_a_timeout_cheaper_than_a_collision_again():
    p = plan(stage_under_active(["collision"] * 4 + ["timeout"] + ["success"] * 5))
    assert p.coefficients["collision"] == BASE_COEFFICIENTS["collision"] * STEP  # the collision rule raised it first
    assert p.coefficients["timeout"] == pytest.approx(p.coefficients["collision"] * TIMEOUT_SHARE)
    assert any("collisions dominate the traffic cells' episodes" in f for f in p.findings)


def test_the_empty_road_does_not_say_which_failure_dominates_traffic():
    # collisions on the empty road only: no traffic cell measured, so the timeout stays at the collision's price
    p = plan(stage_under_active(["collision"] * 2 + ["success"] * 8, cell="empty/normal"))
    assert p.coefficients["timeout"] == p.coefficients["collision"]
    assert any("no episode with traffic has said yet" in f for f in p.findings)


def test_a_reviewer_keeping_the_timeout_term_stops_its_pricing():
    p = plan(steering=Steering(components={"timeout": "keep"}))
    assert p.coefficients["timeout"] == BASE_COEFFICIENTS["timeout"]
    assert not any("Timeout penalty" in f for f in p.findings)


def test_a_reward_a_reviewer_wrote_keeps_its_timeout_price():
    edited = RewardVersion(stage_index=0, code=ACTIVE, code_hash=code_hash(ACTIVE), author="reviewer alice")
    memory = Memory(scenario="merging", stages=[], reward_versions=[edited])
    p = reward_plan(memory, "merging", ACTIVE, Steering())
    assert p.coefficients["timeout"] == BASE_COEFFICIENTS["timeout"]
    assert not any("Timeout penalty" in f for f in p.findings)


def test_collisions_raise_the_collision_and_headway_penalties():
    p = plan(stage_under_active(["collision"] * 4 + ["success"] * 6))
    assert p.coefficients["collision"] == BASE_COEFFICIENTS["collision"] * STEP
    assert p.coefficients["headway"] == pytest.approx(BASE_COEFFICIENTS["headway"] * STEP)
    assert any("collisions at 40%" in f for f in p.findings)


def test_timeouts_raise_progress_and_the_timeout_penalty_up_to_their_caps():
    stages = [stage_under_active(["timeout"] * 5 + ["success"] * 5, index=i) for i in range(8)]
    p = plan(*stages)
    assert p.coefficients["timeout"] == AUTO_CAPS["timeout"] and p.coefficients["progress"] == AUTO_CAPS["progress"]


def test_a_shaping_term_anti_correlated_with_success_is_lowered():
    # successful episodes changed lanes (-0.05), failed ones did not: the lane-change penalty pays for failing
    outcomes = ["success"] * 5 + ["collision"] * 5
    comps = [{"lane_change": -0.05, "progress": 7.0}] * 5 + [{"lane_change": 0.0, "progress": 2.0}] * 5
    s = stage_under_active(outcomes, comps)
    assert s.success_correlation["lane_change"] <= -ANTI_CORRELATION < s.success_correlation["progress"]
    p = plan(s)
    assert p.coefficients["lane_change"] == pytest.approx(BASE_COEFFICIENTS["lane_change"] / STEP, abs=1e-4)
    assert p.coefficients["progress"] == BASE_COEFFICIENTS["progress"]  # tracks success: left alone
    assert any("lane_change term's episode sum correlates with success at -1.00" in f for f in p.findings)
    assert any("the penalty falls mostly on episodes that succeed" in f for f in p.findings)


def test_the_correlation_rule_acts_once_per_revision_and_stops_at_its_floor():
    from learningflow.agents.offline import CORRELATION_FLOOR

    outcomes = ["success"] * 5 + ["collision"] * 5
    comps = [{"lane_change": -0.05}] * 5 + [{"lane_change": 0.0}] * 5
    many = [stage_under_active(outcomes, comps, index=i) for i in range(10)]  # ten stages under the active reward
    assert plan(*many).coefficients["lane_change"] == pytest.approx(BASE_COEFFICIENTS["lane_change"] / STEP, abs=1e-4)
    floor = CORRELATION_FLOOR * BASE_COEFFICIENTS["lane_change"]
    low = ACTIVE.replace("-0.05 if state.lane_changed", f"-{floor:g} if state.lane_changed")
    episodes = [
        {"outcome": o, "ret": 0.0, "components": c, "cell": "low/normal"} for o, c in zip(outcomes, comps, strict=True)
    ]
    under_low = summarize_stage(0, "low/normal", episodes, code_hash(low))
    assert read_coefficients(low, "merging")["lane_change"] == pytest.approx(floor)
    p = reward_plan(Memory(scenario="merging", stages=[under_low]), "merging", low, Steering())
    assert p.coefficients["lane_change"] == pytest.approx(floor)  # at the floor already: not lowered further
    assert not any("lane_change term's episode sum" in f for f in p.findings)


def test_a_term_the_reviewer_keeps_is_not_lowered():
    comps = [{"lane_change": -0.05}] * 5 + [{"lane_change": 0.0}] * 5
    s = stage_under_active(["success"] * 5 + ["timeout"] * 5, comps)
    p = plan(s, steering=Steering(components={"lane_change": "keep"}))
    assert p.coefficients["lane_change"] == BASE_COEFFICIENTS["lane_change"]
    assert any("Reviewer asked to keep lane_change" in f for f in p.findings)


def test_stages_under_an_earlier_reward_do_not_count():
    earlier = summarize_stage(
        0, "low/normal", [{"outcome": "collision", "ret": 0.0, "components": {}, "cell": "low/normal"}] * 10, "old"
    )
    assert plan(earlier).coefficients["collision"] == BASE_COEFFICIENTS["collision"]
