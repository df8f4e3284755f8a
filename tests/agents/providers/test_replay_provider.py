"""ReplayProvider: recorded replies come back in order per role; misuse fails clearly."""

from __future__ import annotations

import json

import pytest
from learningflow.agents.providers import (
    ChatProvider,
    LLMSettings,
    OpenAICompatProvider,
    ProviderError,
    RecordingProvider,
    ReplayProvider,
    build_provider,
)
from pydantic import ValidationError

from tests.support import openai_server as script

MSG = [{"role": "user", "content": "next?"}]
TRANSCRIPT = [
    {
        "role": "curriculum_generation",
        "response": "c1",
        "prompt_tokens": 10,
        "completion_tokens": 3,
        "model": "gpt-x",
        "prompt": "ignored extra field",
    },
    {"role": "reward_generation", "response": "r1"},
    {"role": "curriculum_generation", "response": "c2"},
]


def test_replies_in_order_per_role_interleaving_freely():
    provider = ReplayProvider(TRANSCRIPT)
    assert isinstance(provider, ChatProvider) and provider.name == "replay"
    assert provider.complete(MSG, role="reward_generation").text == "r1"
    first = provider.complete(MSG, role="curriculum_generation")
    assert (first.text, first.model, first.prompt_tokens, first.completion_tokens) == (
        "c1",
        "gpt-x",
        10,
        3,
    )
    assert first.provider == "replay" and first.cost_usd == 0.0
    assert provider.complete(MSG, role="curriculum_generation").text == "c2"
    assert provider.remaining() == 0


def test_exhausted_role_is_a_clear_error():
    provider = ReplayProvider(TRANSCRIPT)
    provider.complete(MSG, role="reward_generation")
    with pytest.raises(ProviderError, match="exhausted for role 'reward_gen.*all 1") as info:
        provider.complete(MSG, role="reward_generation")
    assert info.value.kind == "replay_exhausted" and not info.value.retryable


def test_unrecorded_role_names_the_recorded_ones():
    with pytest.raises(ProviderError, match="no call for role 'reward_analysis'.*curriculum_gen"):
        ReplayProvider(TRANSCRIPT).complete(MSG, role="reward_analysis")


def test_strict_order_rejects_a_role_out_of_sequence():
    provider = ReplayProvider(TRANSCRIPT, strict_order=True)
    with pytest.raises(ProviderError, match="call 1 .* 'curriculum_generation', but role 'reward"):
        provider.complete(MSG, role="reward_generation")
    assert [provider.complete(MSG, role=e["role"]).text for e in TRANSCRIPT] == ["c1", "r1", "c2"]


def test_recorded_error_is_raised_again():
    provider = ReplayProvider([{"role": "reward_generation", "error": "HTTP 503 after 5 attempts"}])
    with pytest.raises(ProviderError, match="failed as recorded: HTTP 503"):
        provider.complete(MSG, role="reward_generation")


def test_transcript_from_json_file_and_factory(tmp_path):
    path = tmp_path / "transcript.json"
    path.write_text(json.dumps(TRANSCRIPT), encoding="utf-8")
    assert ReplayProvider(path).complete(MSG, role="reward_generation").text == "r1"
    provider = build_provider("replay", LLMSettings(replay_transcript=path, model="recorded"))
    assert isinstance(provider, ReplayProvider)
    assert provider.complete(MSG, role="reward_generation").model == "recorded"


def test_bad_transcripts_are_rejected(tmp_path):
    with pytest.raises(ValidationError, match="exactly one of 'response' or 'error'"):
        ReplayProvider([{"role": "x"}])
    with pytest.raises(ValidationError, match="role"):
        ReplayProvider([{"response": "no role"}])
    broken = tmp_path / "broken.json"
    broken.write_text("[{", encoding="utf-8")
    with pytest.raises(ValueError, match="cannot read replay transcript .*broken.json"):
        ReplayProvider(broken)


def test_factory_needs_a_transcript_and_a_known_kind():
    with pytest.raises(ValueError, match="replay_transcript"):
        build_provider("replay", LLMSettings())
    with pytest.raises(ValueError, match="unknown provider kind 'gpt'.*openai, replay"):
        build_provider("gpt", LLMSettings())


def test_recording_over_http_replays_identically(openai_server, make_settings, tmp_path):
    openai_server.enqueue(script.completion("analysis text"), script.error(400, "bad"), script.completion("code"))
    recorder = RecordingProvider(OpenAICompatProvider(make_settings()))
    first = recorder.complete(MSG, role="reward_analysis")
    with pytest.raises(ProviderError):
        recorder.complete(MSG, role="reward_generation")
    second = recorder.complete(MSG, role="reward_generation")
    path = recorder.save(tmp_path / "run.json")

    replay = build_provider("replay", LLMSettings(replay_transcript=path))
    assert replay.complete(MSG, role="reward_analysis").text == first.text
    with pytest.raises(ProviderError, match="failed as recorded: .*HTTP 400: bad"):
        replay.complete(MSG, role="reward_generation")
    again = replay.complete(MSG, role="reward_generation")
    assert (again.text, again.prompt_tokens) == (second.text, second.prompt_tokens)
