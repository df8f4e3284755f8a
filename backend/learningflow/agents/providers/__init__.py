"""Chat providers for the agent team: OpenAI-compatible HTTP, recording, replay; one interface."""

from learningflow.agents.providers.base import ChatMessage, ChatProvider, ChatResult, ProviderError
from learningflow.agents.providers.factory import PROVIDER_KINDS, build_provider
from learningflow.agents.providers.openai_compat import OpenAICompatProvider
from learningflow.agents.providers.recording import RecordingProvider
from learningflow.agents.providers.replay import ReplayProvider, TranscriptEntry, load_transcript
from learningflow.agents.providers.settings import LLMSettings, ModelPrice

__all__ = [
    "PROVIDER_KINDS",
    "ChatMessage",
    "ChatProvider",
    "ChatResult",
    "LLMSettings",
    "ModelPrice",
    "OpenAICompatProvider",
    "ProviderError",
    "RecordingProvider",
    "ReplayProvider",
    "TranscriptEntry",
    "build_provider",
    "load_transcript",
]
