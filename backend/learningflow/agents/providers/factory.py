"""Pick a provider by name: "openai" (any OpenAI-compatible server) or "replay"."""

from __future__ import annotations

from learningflow.agents.providers.base import ChatProvider
from learningflow.agents.providers.openai_compat import OpenAICompatProvider
from learningflow.agents.providers.replay import ReplayProvider
from learningflow.agents.providers.settings import LLMSettings

PROVIDER_KINDS = ("openai", "replay")


def build_provider(kind: str, settings: LLMSettings) -> ChatProvider:
    """The provider of this kind; "replay" reads settings.replay_transcript."""
    if kind == "openai":
        return OpenAICompatProvider(settings)
    if kind == "replay":
        if settings.replay_transcript is None:
            raise ValueError("provider 'replay' needs settings.replay_transcript (a JSON file)")
        return ReplayProvider(settings.replay_transcript, model=settings.model)
    raise ValueError(f"unknown provider kind {kind!r}; expected one of {', '.join(PROVIDER_KINDS)}")
