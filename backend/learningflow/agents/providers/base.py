"""What every chat provider speaks: messages in, one ChatResult out, or a ProviderError."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, Protocol, TypedDict, runtime_checkable


class ChatMessage(TypedDict):
    """One chat turn in the OpenAI shape."""

    role: Literal["system", "user", "assistant"]
    content: str


@dataclass(frozen=True)
class ChatResult:
    """One completed call: the raw reply text and what it cost.

    Token counts are None when the server did not report usage; cost_usd is None when the
    model is not in the price table (unknown cost is not the same as free).
    """

    text: str
    model: str  # the model the server says answered (falls back to the requested one)
    provider: str  # provider name, e.g. "openai" or "replay"
    prompt_tokens: int | None
    completion_tokens: int | None
    latency_ms: float  # wall time of the whole call, retries and backoff included
    cost_usd: float | None
    finish_reason: str | None = None
    attempts: int = 1  # HTTP attempts made, 1 when the first one succeeded


@runtime_checkable
class ChatProvider(Protocol):
    """A source of chat completions; `role` is the agent role asking (for logs and replay)."""

    name: str
    model: str
    is_llm: bool  # False for the offline rule-based team, shown as "no LLM"

    def complete(self, messages: list[ChatMessage], *, role: str) -> ChatResult: ...


class ProviderError(RuntimeError):
    """A call that failed for good; the message is meant for a person and never holds a key.

    `retryable` says whether trying again later may succeed (rate limit, outage, timeout) as
    opposed to a request that will keep failing (bad key, unknown model, malformed reply).
    """

    def __init__(
        self,
        message: str,
        *,
        retryable: bool,
        kind: str,
        endpoint: str | None = None,
        attempts: int = 0,
        status_code: int | None = None,
    ) -> None:
        super().__init__(message)
        self.message = message
        self.retryable = retryable
        self.kind = kind  # short machine-readable cause, e.g. "rate_limited", "timeout"
        self.endpoint = endpoint
        self.attempts = attempts
        self.status_code = status_code

    def __repr__(self) -> str:
        return (
            f"ProviderError(kind={self.kind!r}, retryable={self.retryable}, "
            f"attempts={self.attempts}, status_code={self.status_code}, message={self.message!r})"
        )
