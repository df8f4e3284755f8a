"""LLMSettings: typed, unknown keys and variables rejected, the key never inside."""

from __future__ import annotations

import pytest
from learningflow.agents.providers import LLMSettings, OpenAICompatProvider, build_provider
from pydantic import ValidationError


def test_unknown_keyword_is_rejected():
    with pytest.raises(ValidationError, match="temprature"):
        LLMSettings(temprature=0.3)


def test_unknown_price_field_is_rejected():
    with pytest.raises(ValidationError, match="prompt_per_1000"):
        LLMSettings(prices={"m": {"prompt_per_1000": 1.0, "completion_per_1k": 1.0}})


def test_misspelt_environment_variable_is_rejected(monkeypatch):
    monkeypatch.setenv("LEARNINGFLOW_LLM_MODLE", "gpt-4o")
    with pytest.raises(ValidationError, match="LEARNINGFLOW_LLM_MODLE"):
        LLMSettings()


def test_read_from_environment(monkeypatch):
    monkeypatch.setenv("LEARNINGFLOW_LLM_BASE_URL", "http://localhost:11434/v1/")
    monkeypatch.setenv("LEARNINGFLOW_LLM_MODEL", "llama3.1:8b")
    monkeypatch.setenv("LEARNINGFLOW_LLM_MAX_RETRIES", "7")
    monkeypatch.setenv("LEARNINGFLOW_LLM_PRICES", '{"llama3.1:8b": {"prompt_per_1k": 0, "completion_per_1k": 0}}')
    settings = LLMSettings()
    assert settings.base_url == "http://localhost:11434/v1"
    assert settings.model == "llama3.1:8b" and settings.max_retries == 7
    assert settings.prices["llama3.1:8b"].completion_per_1k == 0


def test_a_key_pasted_as_api_key_env_is_rejected_without_echo():
    pasted = "sk-proj-abc123-secret"
    with pytest.raises(ValidationError) as info:
        LLMSettings(api_key_env=pasted)
    assert "NAME of an environment variable" in str(info.value)
    assert pasted not in str(info.value) and pasted not in repr(info.value)


def test_key_is_nowhere_in_settings_or_provider(monkeypatch):
    monkeypatch.setenv("OPENAI_API_KEY", "sk-live-do-not-store")
    settings = LLMSettings()
    provider = build_provider("openai", settings)
    assert isinstance(provider, OpenAICompatProvider)
    for text in (settings.model_dump_json(), repr(settings), str(settings), repr(provider)):
        assert "sk-live-do-not-store" not in text
    assert settings.api_key_env == "OPENAI_API_KEY"


@pytest.mark.parametrize(
    ("values", "match"),
    [
        ({"base_url": "localhost:8000/v1"}, "http"),
        ({"temperature": 3.0}, "temperature"),
        ({"timeout_s": 0}, "timeout_s"),
        ({"max_retries": -1}, "max_retries"),
        ({"backoff_initial_s": 2.0, "backoff_max_s": 1.0}, "backoff_max_s"),
    ],
)
def test_out_of_range_values_are_rejected(values, match):
    with pytest.raises(ValidationError, match=match):
        LLMSettings(**values)
