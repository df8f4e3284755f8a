"""The planning round in-process: provider adapter, registry, pausing, reproducible replay, K ranking."""

from __future__ import annotations

import pytest
from learningflow.agents.llm import ProviderTeam, to_messages
from learningflow.agents.memory import Memory
from learningflow.agents.offline import OfflineTeam
from learningflow.agents.providers import ReplayProvider
from learningflow.agents.registry import TEAMS, get_team
from learningflow.agents.team import PlanningContext, PlanningPaused, plan_proposal
from learningflow.sim.scenarios import default_reward_code

from tests.support.openai_server import CURRICULUM_JSON, NO_CODE_BLOCK, PLAIN_TEXT, REWARD_OK, fenced_python

ROUND = ["curriculum_analysis", "curriculum_generation", "reward_analysis", "reward_generation"]
SHORT_REWARD = fenced_python(
    "def reward(state):\n    c = {'progress': 0.1 * state.progress}\n    return sum(c.values()), c"
)


def _ctx(**overrides) -> PlanningContext:
    values = dict(
        scenario="merging",
        stage_index=0,
        total_stages=3,
        memory=Memory(scenario="merging"),
        active_reward_code=default_reward_code("merging"),
        eps=0.3,
        dry_run=False,  # the dry run is exercised by the live tests
    )
    return PlanningContext(**{**values, **overrides})


def _transcript(*texts: str, roles=ROUND) -> list[dict]:
    return [{"role": role, "response": text} for role, text in zip(roles, texts, strict=True)]


def test_messages_split_role_statement_from_the_rest():
    assert to_messages("You are the X agent.\n\n## Task\nDo it.") == [
        {"role": "system", "content": "You are the X agent."},
        {"role": "user", "content": "## Task\nDo it."},
    ]
    assert to_messages("just one paragraph") == [{"role": "user", "content": "just one paragraph"}]


def test_provider_team_maps_results_and_unknown_figures_to_zero():
    team = ProviderTeam(ReplayProvider(_transcript(PLAIN_TEXT, CURRICULUM_JSON, PLAIN_TEXT, REWARD_OK)))
    assert team.is_llm and team.label == "LLM team (replay: replay)"
    draft = plan_proposal(_ctx(), team)
    assert draft.error == "" and draft.cell == "medium/normal" and "def reward(state):" in draft.reward_code
    assert [c.role for c in draft.calls] == ROUND
    reply = draft.calls[0].reply
    assert (reply.provider, reply.prompt_tokens, reply.completion_tokens, reply.cost_usd) == ("replay", 0, 0, 0.0)


def test_a_recorded_round_replays_to_the_same_proposal():
    first = plan_proposal(
        _ctx(),
        ProviderTeam(
            ReplayProvider(
                _transcript(
                    PLAIN_TEXT, "{", CURRICULUM_JSON, PLAIN_TEXT, REWARD_OK, roles=[ROUND[0], ROUND[1], *ROUND[1:]]
                )
            )
        ),
    )
    recorded = [{"role": c.role, "response": c.reply.text, "prompt": c.prompt} for c in first.calls]
    again = plan_proposal(_ctx(), ProviderTeam(ReplayProvider(recorded, strict_order=True)))
    assert (again.cell, again.reward_code, again.error) == (first.cell, first.reward_code, first.error)
    assert [c.prompt for c in again.calls] == [r["prompt"] for r in recorded]  # same prompts, re-ask included


def test_without_analysis_the_analysis_agents_are_not_asked():
    team = ProviderTeam(ReplayProvider(_transcript(CURRICULUM_JSON, REWARD_OK, roles=ROUND[1::2])))
    draft = plan_proposal(_ctx(with_analysis=False), team)
    assert [c.role for c in draft.calls] == ["curriculum_generation", "reward_generation"]
    assert draft.curriculum_analysis == draft.reward_analysis == "" and draft.error == ""


def test_provider_failure_pauses_the_round_and_keeps_the_calls():
    transcript = [*_transcript(PLAIN_TEXT, CURRICULUM_JSON, roles=ROUND[:2]), {"role": ROUND[2], "error": "HTTP 503"}]
    with pytest.raises(PlanningPaused) as info:
        plan_proposal(_ctx(), ProviderTeam(ReplayProvider(transcript)))
    assert "reward analysis agent could not be reached" in info.value.reason and "resume" in info.value.reason
    assert [c.role for c in info.value.calls] == ROUND[:3]
    assert info.value.calls[-1].reply is None and "HTTP 503" in info.value.calls[-1].error


def test_reask_cap_ends_in_a_failed_draft_with_the_error():
    texts = (PLAIN_TEXT, CURRICULUM_JSON, PLAIN_TEXT, NO_CODE_BLOCK, NO_CODE_BLOCK)
    team = ProviderTeam(ReplayProvider(_transcript(*texts, roles=[*ROUND, ROUND[3]])))
    draft = plan_proposal(_ctx(max_reasks=1), team)
    assert draft.reward_code == "" and "no ```python block found" in draft.error
    assert "Your previous answer was rejected" in draft.calls[-1].prompt


def test_k_candidates_are_ranked_and_the_best_proposed():
    texts = (PLAIN_TEXT, CURRICULUM_JSON, PLAIN_TEXT, REWARD_OK, NO_CODE_BLOCK, SHORT_REWARD, REWARD_OK)
    roles = [*ROUND, *[ROUND[3]] * 3]
    seen = []

    def ranker(codes, cell):  # a stand-in evaluation: shorter programs score higher
        seen.append((len(codes), cell))
        return [{"score": -len(c), "episodes": 1} for c in codes]

    draft = plan_proposal(
        _ctx(reward_candidates=3, max_reasks=1), ProviderTeam(ReplayProvider(_transcript(*texts, roles=roles))), ranker
    )
    assert seen == [(2, "medium/normal")]  # candidates 0 and 2 are the same program
    assert [c.rank for c in draft.candidates] == [2, 1, 3]  # equal scores: the earlier candidate first
    assert draft.reward_code == draft.candidates[1].code and "0.1 * state.progress" in draft.reward_code
    assert draft.candidates[1].error == "" and all(c.evaluation for c in draft.candidates)


def test_identical_candidates_are_evaluated_once():
    seen = []

    def ranker(codes, cell):
        seen.append(list(codes))
        return [{"score": 0.5, "episodes": 1} for _ in codes]

    draft = plan_proposal(_ctx(reward_candidates=3), OfflineTeam(), ranker)
    # the rule-based team answers its revision, the active reward, its revision again: two programs
    assert len(seen) == 1 and len(seen[0]) == 2
    assert draft.candidates[0].code == draft.candidates[2].code != draft.candidates[1].code
    assert [c.rank for c in draft.candidates] == [1, 2, 3] and draft.reward_code == draft.candidates[0].code


@pytest.mark.parametrize(("kept_score", "wins"), [(0.9, "kept"), (0.1, "revision")])
def test_the_rule_based_revision_replaces_the_active_reward_only_if_it_ranks_first(kept_score, wins):
    active = default_reward_code("merging")

    def ranker(codes, cell):
        return [{"score": kept_score if code.strip() == active.strip() else 0.5, "episodes": 4} for code in codes]

    draft = plan_proposal(_ctx(reward_candidates=2), OfflineTeam(), ranker)
    revision, kept = draft.candidates
    assert kept.code.strip() == active.strip() and revision.code.strip() != active.strip()
    assert draft.reward_code == (kept.code if wins == "kept" else revision.code)
    assert "the revision replaces the active reward only if it ranks first" in draft.reward_analysis
    assert ("the revision analysed below was not adopted" in draft.reward_analysis) == (wins == "kept")


def test_registry_names_teams_and_labels_the_offline_one():
    assert set(TEAMS) == {"offline", "openai", "replay"}
    offline = get_team("offline")
    assert isinstance(offline, OfflineTeam) and "no LLM" in offline.label and not offline.is_llm
    with pytest.raises(ValueError, match="valid teams: offline, openai, replay"):
        get_team("gpt")


def test_llm_teams_read_their_settings_from_the_environment(monkeypatch, tmp_path):
    monkeypatch.setenv("LEARNINGFLOW_LLM_MODEL", "qwen2.5-coder")
    monkeypatch.setenv("LEARNINGFLOW_LLM_BASE_URL", "http://127.0.0.1:9/v1")
    assert get_team("openai").label == "LLM team (openai: qwen2.5-coder)"
    with pytest.raises(ValueError, match="replay_transcript"):
        get_team("replay")
    path = tmp_path / "t.json"
    path.write_text('[{"role": "curriculum_analysis", "response": "ok"}]')
    monkeypatch.setenv("LEARNINGFLOW_LLM_REPLAY_TRANSCRIPT", str(path))
    assert get_team("replay").label == "LLM team (replay: qwen2.5-coder)"


def test_an_llm_reward_identical_to_the_active_one_is_said_unchanged():
    active = default_reward_code("merging")
    team = ProviderTeam(ReplayProvider(_transcript(PLAIN_TEXT, CURRICULUM_JSON, PLAIN_TEXT, fenced_python(active))))
    draft = plan_proposal(_ctx(), team)
    assert draft.error == "" and draft.reward_code.strip() == active.strip()
    assert draft.reward_analysis.startswith("**Unchanged:** the proposed reward is identical to the active reward")
    changed = ProviderTeam(ReplayProvider(_transcript(PLAIN_TEXT, CURRICULUM_JSON, PLAIN_TEXT, REWARD_OK)))
    assert "Unchanged" not in plan_proposal(_ctx(), changed).reward_analysis
