"""Chat completions from any OpenAI-compatible endpoint, with our own retry loop.

The SDK's own retries are off (max_retries=0) so that every attempt, delay and failure is
ours to count, log and report. The key is read from the environment on every request.
"""

from __future__ import annotations

import logging
import os
import random
import time

import openai

from learningflow.agents.providers.backoff import backoff_delay
from learningflow.agents.providers.base import ChatMessage, ChatResult, ProviderError
from learningflow.agents.providers.failures import AttemptFailure, classify
from learningflow.agents.providers.pricing import cost_usd
from learningflow.agents.providers.settings import LLMSettings
from learningflow.agents.providers.wire import MalformedResponse, parse_completion

log = logging.getLogger(__name__)

_NO_KEY = "no-key"  # sent when api_key_env is None; local servers ignore it


class OpenAICompatProvider:
    """A ChatProvider for OpenAI, vLLM, Ollama, llama.cpp server, LM Studio ... by base URL."""

    name = "openai"
    is_llm = True

    def __init__(self, settings: LLMSettings, *, rng: random.Random | None = None) -> None:
        self.settings = settings
        self.model = settings.model
        self._rng = rng or random.Random()
        self._client = openai.OpenAI(
            base_url=settings.base_url,
            api_key=self._read_key,  # called by the SDK for every request
            timeout=settings.timeout_s,
            max_retries=0,
        )

    def __repr__(self) -> str:
        return f"OpenAICompatProvider(base_url={self.settings.base_url!r}, model={self.model!r})"

    @property
    def endpoint(self) -> str:
        return f"{self.settings.base_url}/chat/completions"

    def _secret(self) -> str | None:
        """The current key, only to scrub it from server messages."""
        return os.environ.get(self.settings.api_key_env) if self.settings.api_key_env else None

    def _read_key(self) -> str:
        name = self.settings.api_key_env
        if name is None:
            return _NO_KEY
        return os.environ.get(name, "")

    def _require_key(self) -> None:
        name = self.settings.api_key_env
        if name is not None and not os.environ.get(name):
            raise ProviderError(
                f"LLM call to {self.endpoint} not attempted: the environment variable {name} "
                "(settings.api_key_env) is not set. Export the API key there, or set "
                "api_key_env to null for a server that needs no key.",
                retryable=False,
                kind="missing_key",
                endpoint=self.endpoint,
            )

    def complete(self, messages: list[ChatMessage], *, role: str) -> ChatResult:
        """One chat completion; retries transient failures, then raises ProviderError."""
        if not messages:
            raise ValueError("complete() needs at least one message")
        self._require_key()  # the key itself is never held in this frame's locals
        attempts_allowed = 1 + self.settings.max_retries
        started = time.perf_counter()
        failure: AttemptFailure | None = None
        for attempt in range(1, attempts_allowed + 1):
            failure = None
            try:
                body = self._post(messages)
            except openai.OpenAIError as exc:
                # Converted here, raised outside: the SDK exception (whose request carries the
                # Authorization header) must not ride along as __context__ of our error.
                failure = classify(exc, timeout_s=self.settings.timeout_s, secret=self._secret())
            if failure is None:
                try:
                    completion, text = parse_completion(body)
                except MalformedResponse as exc:
                    failure = AttemptFailure("malformed_response", str(exc), False)
                else:
                    return self._result(completion, text, started, attempt)
            if not failure.retryable or attempt == attempts_allowed:
                break
            delay = backoff_delay(
                attempt,
                initial_s=self.settings.backoff_initial_s,
                max_s=self.settings.backoff_max_s,
                retry_after_s=failure.retry_after_s,
                rng=self._rng,
            )
            log.warning(
                "LLM call for role %r to %s failed on attempt %d/%d: %s; retrying in %.2f s",
                role,
                self.endpoint,
                attempt,
                attempts_allowed,
                failure.description,
                delay,
            )
            time.sleep(delay)
        assert failure is not None
        raise self._error(failure, role, attempt)

    def _post(self, messages: list[ChatMessage]) -> str:
        """One HTTP attempt, returning the raw body text; the SDK response (which holds the
        request headers) never leaves this frame."""
        create = self._client.chat.completions.with_raw_response.create
        return create(**self._request(messages)).http_response.text

    def _request(self, messages: list[ChatMessage]) -> dict:
        request: dict = {
            "model": self.model,
            "messages": list(messages),
            "temperature": self.settings.temperature,
        }
        if self.settings.max_tokens is not None:
            request["max_tokens"] = self.settings.max_tokens
        return request

    def _result(self, completion, text: str, started: float, attempts: int) -> ChatResult:
        usage = completion.usage
        prompt_tokens = usage.prompt_tokens if usage else None
        completion_tokens = usage.completion_tokens if usage else None
        answered = completion.model or self.model
        return ChatResult(
            text=text,
            model=answered,
            provider=self.name,
            prompt_tokens=prompt_tokens,
            completion_tokens=completion_tokens,
            latency_ms=(time.perf_counter() - started) * 1000,
            cost_usd=cost_usd(
                self.settings.prices,
                answered,
                prompt_tokens,
                completion_tokens,
                fallback_model=self.model,
            ),
            finish_reason=completion.choices[0].finish_reason,
            attempts=attempts,
        )

    def _error(self, failure: AttemptFailure, role: str, attempts: int) -> ProviderError:
        if failure.retryable:
            verdict = f"gave up after {attempts} attempt{'s' if attempts > 1 else ''}"
            advice = "the service may be overloaded or down; the run can be resumed later"
        else:
            verdict = f"failed on attempt {attempts}, not retried"
            advice = "retrying will not help until the request or settings are fixed"
        message = (
            f"LLM call for role {role!r} to {self.endpoint} (model {self.model!r}) {verdict}: "
            f"{failure.description}. {advice.capitalize()}."
        )
        log.error("%s", message)
        return ProviderError(
            message,
            retryable=failure.retryable,
            kind=failure.kind,
            endpoint=self.endpoint,
            attempts=attempts,
            status_code=failure.status_code,
        )
