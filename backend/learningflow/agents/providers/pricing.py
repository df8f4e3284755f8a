"""Cost of a call from the settings' price table."""

from __future__ import annotations

from collections.abc import Mapping

from learningflow.agents.providers.settings import ModelPrice


def cost_usd(
    prices: Mapping[str, ModelPrice],
    model: str,
    prompt_tokens: int | None,
    completion_tokens: int | None,
    *,
    fallback_model: str | None = None,
) -> float | None:
    """USD for the tokens used, or None when the model has no price or usage is unknown.

    Servers often answer with a dated model name ("gpt-4o-2024-08-06"); `fallback_model`
    (the requested name) is tried when the answered name has no entry.
    """
    price = prices.get(model) or (prices.get(fallback_model) if fallback_model else None)
    if price is None or prompt_tokens is None or completion_tokens is None:
        return None
    usd = prompt_tokens * price.prompt_per_1k + completion_tokens * price.completion_per_1k
    return usd / 1000
