"""One failed HTTP attempt as a plain, key-free description plus a retry verdict."""

from __future__ import annotations

from dataclasses import dataclass

import openai

_BODY_EXCERPT = 300  # characters of a server's error message kept for the reader


@dataclass(frozen=True)
class AttemptFailure:
    """One failed attempt: what happened, in words, and whether another attempt may help."""

    kind: str
    description: str
    retryable: bool
    status_code: int | None = None
    retry_after_s: float | None = None


def scrub(text: str, secret: str | None) -> str:
    """The text with every occurrence of the secret replaced by '***'."""
    return text.replace(secret, "***") if secret else text


def _server_message(exc: openai.APIStatusError) -> str:
    body = exc.body
    if isinstance(body, dict):
        inner = body.get("error", body)
        message = inner.get("message") if isinstance(inner, dict) else inner
        text = str(message) if message is not None else ""
    else:
        text = exc.response.text if body is None else str(body)
    text = " ".join(text.split())
    return text[:_BODY_EXCERPT] + ("..." if len(text) > _BODY_EXCERPT else "")


def _retry_after(exc: openai.APIStatusError) -> float | None:
    value = exc.response.headers.get("retry-after")
    try:
        return float(value) if value is not None else None
    except ValueError:
        return None  # an HTTP date; the backoff schedule applies instead


def classify(exc: openai.OpenAIError, *, timeout_s: float, secret: str | None) -> AttemptFailure:
    """Retry on timeouts, connection errors, 408, 429 and 5xx; fail fast on any other 4xx."""
    if isinstance(exc, openai.APITimeoutError):
        return AttemptFailure("timeout", f"no response within {timeout_s:g} s", True)
    if isinstance(exc, openai.APIConnectionError):
        cause = type(exc.__cause__).__name__ if exc.__cause__ else "connection error"
        return AttemptFailure("connection", f"could not connect ({cause})", True)
    if isinstance(exc, openai.APIStatusError):
        status = exc.status_code
        said = scrub(_server_message(exc), secret)
        detail = f"HTTP {status}" + (f": {said}" if said else "")
        if status == 429:
            return AttemptFailure("rate_limited", detail, True, status, _retry_after(exc))
        if status == 408:
            return AttemptFailure("timeout", detail, True, status)
        if status >= 500:
            return AttemptFailure("server_error", detail, True, status, _retry_after(exc))
        hint = {
            401: " (check the API key variable named by api_key_env)",
            403: " (the key is not allowed to use this model or endpoint)",
            404: " (check base_url and model)",
        }.get(status, "")
        return AttemptFailure("client_error", detail + hint, False, status)
    if isinstance(exc, openai.APIResponseValidationError):
        return AttemptFailure("malformed_response", "the response did not have the expected shape", False)
    return AttemptFailure("client_error", scrub(f"{type(exc).__name__}: {exc}", secret), False)
