"""An LLM agent team: any ChatProvider answers every role through the rendered prompt.

The prompt's first paragraph (the "You are the ... agent" line) becomes the system message,
the rest the user message; a ProviderError is left to the planning round (it pauses the run).
"""

from __future__ import annotations

from learningflow.agents.providers import ChatMessage, ChatProvider
from learningflow.agents.team import AgentReply, PlanningContext


def to_messages(prompt: str) -> list[ChatMessage]:
    """System message = the role statement before the first blank line; user message = the rest."""
    head, sep, rest = prompt.strip().partition("\n\n")
    if not sep or not rest.strip():
        return [{"role": "user", "content": prompt.strip()}]
    return [{"role": "system", "content": head.strip()}, {"role": "user", "content": rest.strip()}]


class ProviderTeam:
    """Adapts a ChatProvider to the Responder protocol of the planning round."""

    def __init__(self, provider: ChatProvider, label: str | None = None):
        self.provider = provider
        self.is_llm = provider.is_llm
        self.label = label or (
            f"LLM team ({provider.name}: {provider.model})" if provider.is_llm else f"{provider.name} (no LLM)"
        )

    def respond(self, role: str, prompt: str, ctx: PlanningContext, inputs: dict) -> AgentReply:
        result = self.provider.complete(to_messages(prompt), role=role)
        return AgentReply(
            text=result.text,
            provider=result.provider,
            model=result.model,
            prompt_tokens=result.prompt_tokens or 0,
            completion_tokens=result.completion_tokens or 0,
            cost_usd=result.cost_usd or 0.0,
            latency_ms=result.latency_ms,
        )
