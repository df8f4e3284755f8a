"""Prompt rendering for every role: exact context, loud failures, scenario switch touches only its description."""

from __future__ import annotations

import jinja2
import pytest
from learningflow.agents.memory import Memory, ReviewerNote, StageSummary, Stat
from learningflow.agents.prompts import PromptContextError, render, select
from learningflow.agents.team import PlanningContext, prompt_context
from learningflow.sim.scenarios import SCENARIOS, default_reward_code

# role template -> the inputs the planning round adds to the shared context
ROLE_INPUTS = {
    "curriculum_analysis.j2": {"curriculum_feedback": "FEEDBACK"},
    "curriculum_generation.j2": {
        "curriculum_feedback": "FEEDBACK",
        "curriculum_analysis": "ANALYSIS",
        "previous_error": "",
    },
    "reward_analysis.j2": {"reward_feedback": "FEEDBACK", "cell": "low/normal"},
    "reward_generation.j2": {
        "reward_feedback": "FEEDBACK",
        "reward_analysis": "ANALYSIS",
        "cell": "low/normal",
        "previous_error": "",
        "candidate": 0,
    },
    "curriculum_reflection.j2": {},
    "reward_reflection.j2": {},
}


def _memory(scenario: str) -> Memory:
    stat = Stat(-1.0, 2.5, 6.0, 0.4)
    stage = StageSummary(
        index=0,
        cell="empty/normal",
        episodes=10,
        rates={"success": 0.6, "collision": 0.3, "timeout": 0.1},
        rates_by_cell={"empty/normal": {"success": 0.7, "collision": 0.2, "timeout": 0.1}},
        ret=stat,
        components={"progress": Stat(0.1, 0.5, 0.9, 0.02), "collision": Stat(-10.0, -3.0, 0.0, -0.5)},
        reward_code_hash="ab" * 32,
    )
    note = ReviewerNote("dana", "reject", "Penalise tailgating harder.", 0)
    return Memory(scenario=scenario, stages=[stage], feedback=[note])


def _shared(scenario: str, memory: Memory | None = None) -> dict:
    ctx = PlanningContext(
        scenario=scenario,
        stage_index=1,
        total_stages=4,
        memory=memory or _memory(scenario),
        active_reward_code=default_reward_code("merging"),  # the same code for both scenarios
        eps=0.24,
    )
    return prompt_context(ctx)


def _render(template: str, shared: dict, **overrides) -> str:
    return render(template, **select(template, shared), **{**ROLE_INPUTS[template], **overrides})


@pytest.mark.parametrize("template", sorted(ROLE_INPUTS))
def test_every_role_renders_with_its_context(template):
    text = _render(template, _shared("merging"))
    assert "{{" not in text and "{%" not in text
    if template not in {"curriculum_reflection.j2", "reward_reflection.j2"}:
        assert "Penalise tailgating harder." in text and "dana" in text  # reviewer feedback reaches every agent
        assert "Driving task (context descriptor)" in text


@pytest.mark.parametrize("template", sorted(ROLE_INPUTS))
def test_missing_context_fails_loudly(template):
    shared = select(template, _shared("merging"))
    context = {**shared, **ROLE_INPUTS[template]}
    for name in sorted(context):
        partial = {k: v for k, v in context.items() if k != name}
        with pytest.raises(PromptContextError, match=f"{template} needs {name};"):
            render(template, **partial)


def test_a_missing_attribute_fails_loudly():
    shared = _shared("merging")
    shared["stages"] = [{k: v for k, v in shared["stages"][0].items() if k != "rates"}]
    with pytest.raises(jinja2.UndefinedError, match="rates"):
        _render("curriculum_reflection.j2", shared)


@pytest.mark.parametrize("template", sorted(ROLE_INPUTS))
def test_unknown_context_fails_loudly(template):
    with pytest.raises(PromptContextError, match="does not use reward_feedbak"):
        _render(template, _shared("merging"), reward_feedbak="typo")


def test_a_role_given_another_roles_input_fails():
    with pytest.raises(PromptContextError, match="curriculum_analysis.j2 does not use reward_analysis"):
        _render("curriculum_analysis.j2", _shared("merging"), reward_analysis="misrouted")


@pytest.mark.parametrize("template", sorted(t for t in ROLE_INPUTS if "reflection" not in t))
def test_switching_scenario_changes_only_the_scenario_description(template):
    assert {"merging", "overtaking"} <= set(SCENARIOS)
    merging = _render(template, _shared("merging")).splitlines()
    overtaking = _render(template, _shared("overtaking")).splitlines()
    assert len(merging) == len(overtaking)
    descriptions = set()
    for scenario in ("merging", "overtaking"):
        descriptions |= set(render("parts/context.j2", **select("parts/context.j2", _shared(scenario))).splitlines())
    changed = [(a, b) for a, b in zip(merging, overtaking, strict=True) if a != b]
    assert changed, "the scenario description must differ"
    assert all(a in descriptions and b in descriptions for a, b in changed), changed


def test_reflectors_render_coarse_and_fine_memory():
    memory = _memory("merging")
    reward = _render("reward_reflection.j2", _shared("merging", memory))
    assert "return -1.0 / 2.5 / 6.0, trend 0.4; S/C/TO 60/30/10" in reward  # coarse: return and success
    assert "progress: 0.1 / 0.5 / 0.9, trend 0.02" in reward  # fine: each component
    assert "collision: -10.0 / -3.0 / 0.0, trend -0.5" in reward
    curriculum = _render("curriculum_reflection.j2", _shared("merging", memory))
    assert "stage 0: empty/normal -> 60/30/10 over 10 episodes" in curriculum
    assert "empty/normal 70/20/10" in curriculum  # per cell played


def test_first_round_reflections_say_there_is_no_history():
    empty = Memory(scenario="merging")
    assert "No training has happened yet" in _render("reward_reflection.j2", _shared("merging", empty))
    assert "No training has happened yet" in _render("curriculum_reflection.j2", _shared("merging", empty))


def test_reflections_stay_bounded_on_long_runs():
    base = _memory("merging").stages[0]
    stages = [StageSummary(**{**base.__dict__, "index": i}) for i in range(8)]
    reward = _render("reward_reflection.j2", _shared("merging", Memory(scenario="merging", stages=stages)))
    coarse, fine = reward.split("Fine:")
    assert all(f"- stage {i} on empty/normal" in coarse for i in range(8))  # the whole history, coarse
    assert "last 5 stages" in fine and "- stage 2:" not in fine and "- stage 3:" in fine
