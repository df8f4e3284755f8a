"""Fixtures for provider tests: a live local OpenAI-compatible server and a fake secret key."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import Any

import pytest
from learningflow.agents.providers import LLMSettings

from tests.support.openai_server import OpenAITestServer

KEY_ENV = "LF_TEST_LLM_KEY"
SECRET = "sk-test-3f9c2a71-never-log-me"


@pytest.fixture
def openai_server() -> Iterator[OpenAITestServer]:
    with OpenAITestServer() as server:
        yield server


@pytest.fixture
def api_key(monkeypatch: pytest.MonkeyPatch) -> str:
    monkeypatch.setenv(KEY_ENV, SECRET)
    return SECRET


@pytest.fixture
def make_settings(openai_server: OpenAITestServer, api_key: str) -> Callable[..., LLMSettings]:
    """Settings pointing at the test server, with a short timeout and millisecond backoff."""

    def make(**overrides: Any) -> LLMSettings:
        values: dict[str, Any] = {
            "base_url": openai_server.base_url,
            "model": "test-model",
            "api_key_env": KEY_ENV,
            "timeout_s": 0.5,
            "max_retries": 2,
            "backoff_initial_s": 0.001,
            "backoff_max_s": 0.005,
            "prices": {"test-model": {"prompt_per_1k": 0.5, "completion_per_1k": 1.5}},
        }
        values.update(overrides)
        return LLMSettings(**values)

    return make
