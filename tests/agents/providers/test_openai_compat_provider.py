"""OpenAICompatProvider over real HTTP against the local test server."""

from __future__ import annotations

import logging
import socket
import time

import pytest
from learningflow.agents.providers import (
    ChatMessage,
    ChatProvider,
    LLMSettings,
    OpenAICompatProvider,
    ProviderError,
)

from tests.support import openai_server as script

MESSAGES: list[ChatMessage] = [
    {"role": "system", "content": "You write reward functions."},
    {"role": "user", "content": "Improve the reward."},
]


def _call(provider: OpenAICompatProvider):
    return provider.complete(MESSAGES, role="reward_generation")


def _assert_no_secret(err: ProviderError, caplog: pytest.LogCaptureFixture, secret: str) -> None:
    assert secret not in str(err)
    assert secret not in repr(err)
    assert secret not in caplog.text
    assert all(secret not in str(r.args) for r in caplog.records)
    # the SDK exception (its request holds the Authorization header) is not carried along
    assert err.__cause__ is None and err.__context__ is None
    tb = err.__traceback__  # nor kept in the locals of the provider frames it passed through
    while tb is not None:
        if "learningflow/agents/providers/" in tb.tb_frame.f_code.co_filename:
            assert all(secret not in repr(v) for v in tb.tb_frame.f_locals.values())
        tb = tb.tb_next


def test_happy_path_text_tokens_cost_and_request(openai_server, make_settings, api_key):
    openai_server.enqueue(script.completion(script.REWARD_OK, prompt_tokens=1000, completion_tokens=200))
    provider = OpenAICompatProvider(make_settings(temperature=0.7, max_tokens=256))
    assert isinstance(provider, ChatProvider) and provider.is_llm

    result = _call(provider)

    assert result.text == script.REWARD_OK  # raw reply, untouched
    assert (result.prompt_tokens, result.completion_tokens) == (1000, 200)
    assert result.cost_usd == pytest.approx(1000 / 1000 * 0.5 + 200 / 1000 * 1.5)
    assert result.model == "test-model" and result.provider == "openai"
    assert result.attempts == 1 and result.finish_reason == "stop"
    assert 0 < result.latency_ms < 5000
    [request] = openai_server.requests
    assert request.path == "/v1/chat/completions"
    assert request.headers["authorization"] == f"Bearer {api_key}"
    assert request.body["model"] == "test-model"
    assert request.body["messages"] == MESSAGES
    assert request.body["temperature"] == 0.7 and request.body["max_tokens"] == 256


def test_key_is_read_at_call_time(openai_server, make_settings, monkeypatch):
    provider = OpenAICompatProvider(make_settings())
    monkeypatch.setenv("LF_TEST_LLM_KEY", "sk-rotated")
    openai_server.enqueue(script.completion("ok"))
    _call(provider)
    assert openai_server.requests[0].headers["authorization"] == "Bearer sk-rotated"


def test_dated_model_name_priced_by_requested_model(openai_server, make_settings):
    openai_server.enqueue(script.completion("ok", model="test-model-2026-01-01"))
    result = _call(OpenAICompatProvider(make_settings()))
    assert result.model == "test-model-2026-01-01"
    assert result.cost_usd == pytest.approx(42 / 1000 * 0.5 + 17 / 1000 * 1.5)


def test_unknown_price_and_missing_usage_are_none(openai_server, make_settings):
    openai_server.enqueue(script.completion("a"), script.completion("b", prompt_tokens=None))
    provider = OpenAICompatProvider(make_settings(prices={}))
    assert _call(provider).cost_usd is None
    result = _call(provider)
    assert result.prompt_tokens is None and result.completion_tokens is None
    assert result.cost_usd is None


@pytest.mark.parametrize(
    "text",
    [
        script.PLAIN_TEXT,
        script.NO_CODE_BLOCK,
        script.TWO_CODE_BLOCKS,
        script.WRONG_SIGNATURE,
        script.CODE_THAT_RAISES,
        script.CURRICULUM_JSON,
    ],
)
def test_reply_text_passes_through_verbatim(openai_server, make_settings, text):
    openai_server.enqueue(script.completion(text))
    assert _call(OpenAICompatProvider(make_settings())).text == text


def test_429_then_success_counts_attempts(openai_server, make_settings, caplog, api_key):
    caplog.set_level(logging.DEBUG)
    openai_server.enqueue(script.error(429), script.error(429), script.completion("finally"))
    result = _call(OpenAICompatProvider(make_settings(max_retries=3)))
    assert result.text == "finally" and result.attempts == 3
    assert len(openai_server.requests) == 3
    retries = [r for r in caplog.records if "retrying in" in r.getMessage()]
    assert len(retries) == 2 and "HTTP 429" in retries[0].getMessage()
    assert api_key not in caplog.text


def test_retry_after_header_is_honoured_up_to_the_cap(openai_server, make_settings):
    openai_server.enqueue(script.error(429, retry_after=2.0), script.completion("ok"))
    started = time.monotonic()
    _call(OpenAICompatProvider(make_settings(backoff_max_s=0.1)))
    waited = time.monotonic() - started
    assert 0.1 <= waited < 1.0  # waited for Retry-After, capped at backoff_max_s, not 2 s


def test_500_then_success(openai_server, make_settings):
    openai_server.enqueue(script.error(500), script.completion("ok"))
    result = _call(OpenAICompatProvider(make_settings()))
    assert result.text == "ok" and result.attempts == 2


def test_5xx_exhausted_raises_clear_error_without_key(openai_server, make_settings, caplog, api_key):
    caplog.set_level(logging.DEBUG)
    openai_server.enqueue(*[script.error(503, "upstream overloaded")] * 3)
    provider = OpenAICompatProvider(make_settings(max_retries=2))

    with pytest.raises(ProviderError) as info:
        _call(provider)

    err = info.value
    assert err.retryable and err.kind == "server_error" and err.attempts == 3
    assert err.status_code == 503
    assert err.endpoint == f"{provider.settings.base_url}/chat/completions"
    message = str(err)
    assert err.endpoint in message and "3 attempts" in message
    assert "HTTP 503" in message and "upstream overloaded" in message
    assert "reward_generation" in message and "test-model" in message
    assert len(openai_server.requests) == 3
    _assert_no_secret(err, caplog, api_key)
    assert api_key not in repr(provider)


def test_other_4xx_fails_immediately_and_scrubs_an_echoed_key(openai_server, make_settings, caplog, api_key):
    caplog.set_level(logging.DEBUG)
    openai_server.enqueue(script.error(401, f"Incorrect API key provided: {api_key}."))
    with pytest.raises(ProviderError) as info:
        _call(OpenAICompatProvider(make_settings()))
    err = info.value
    assert not err.retryable and err.kind == "client_error" and err.attempts == 1
    assert "HTTP 401" in str(err) and "***" in str(err) and "api_key_env" in str(err)
    assert len(openai_server.requests) == 1
    _assert_no_secret(err, caplog, api_key)


def test_400_is_not_retried(openai_server, make_settings):
    openai_server.enqueue(script.error(400, "unknown parameter"), script.completion("unused"))
    with pytest.raises(ProviderError, match="not retried.*HTTP 400: unknown parameter"):
        _call(OpenAICompatProvider(make_settings()))
    assert openai_server.remaining == 1


def test_timeout_is_retried_then_raises(openai_server, make_settings, caplog, api_key):
    caplog.set_level(logging.DEBUG)
    slow = script.delayed(script.completion("too late"), 2.0)
    openai_server.enqueue(slow, slow)
    started = time.monotonic()
    with pytest.raises(ProviderError) as info:
        _call(OpenAICompatProvider(make_settings(timeout_s=0.2, max_retries=1)))
    err = info.value
    assert err.kind == "timeout" and err.retryable and err.attempts == 2
    assert "no response within 0.2 s" in str(err) and "2 attempts" in str(err)
    assert time.monotonic() - started < 1.5
    _assert_no_secret(err, caplog, api_key)


def test_timeout_then_success(openai_server, make_settings):
    openai_server.enqueue(script.delayed(script.completion("late"), 2.0), script.completion("ok"))
    result = _call(OpenAICompatProvider(make_settings(timeout_s=0.2)))
    assert result.text == "ok" and result.attempts == 2


def test_connection_refused_is_retried_then_raises(api_key):
    with socket.socket() as sock:  # a port nobody listens on once closed
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    settings = LLMSettings(
        base_url=f"http://127.0.0.1:{port}/v1",
        api_key_env="LF_TEST_LLM_KEY",
        max_retries=2,
        backoff_initial_s=0.001,
        backoff_max_s=0.002,
        timeout_s=0.5,
    )
    with pytest.raises(ProviderError) as info:
        _call(OpenAICompatProvider(settings))
    assert info.value.kind == "connection" and info.value.attempts == 3
    assert "could not connect" in str(info.value) and f":{port}/v1" in str(info.value)


@pytest.mark.parametrize(
    ("reply", "expected"),
    [
        (script.malformed_json(), "body is not valid JSON"),
        (script.not_a_completion(), "not a chat completion.*choices"),
        (script.Scripted(body="<html>bad gateway</html>", content_type="text/html"), "body is not valid JSON.*<html>"),
        (script.Scripted(body={"model": "m", "choices": [{"message": {"content": None}}]}), "content is empty"),
    ],
)
def test_malformed_body_is_a_clear_error(openai_server, make_settings, reply, expected):
    openai_server.enqueue(reply, script.completion("unused"))
    with pytest.raises(ProviderError, match=expected) as info:
        _call(OpenAICompatProvider(make_settings()))
    assert info.value.kind == "malformed_response" and not info.value.retryable
    assert openai_server.remaining == 1  # not retried


def test_missing_key_variable_fails_before_any_request(openai_server, make_settings, monkeypatch):
    monkeypatch.delenv("LF_TEST_LLM_KEY")
    with pytest.raises(ProviderError, match="LF_TEST_LLM_KEY.*is not set") as info:
        _call(OpenAICompatProvider(make_settings()))
    assert info.value.kind == "missing_key" and not info.value.retryable
    assert openai_server.requests == []


def test_no_key_for_local_servers(openai_server, make_settings):
    openai_server.enqueue(script.completion("ok"))
    _call(OpenAICompatProvider(make_settings(api_key_env=None)))
    assert openai_server.requests[0].headers["authorization"] == "Bearer no-key"


def test_empty_messages_rejected(make_settings):
    with pytest.raises(ValueError, match="at least one message"):
        OpenAICompatProvider(make_settings()).complete([], role="x")
