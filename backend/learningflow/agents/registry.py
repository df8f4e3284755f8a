"""Agent teams by name, as stored on a run: "offline" (no LLM), "openai", "replay".

The LLM teams read their connection from `LEARNINGFLOW_LLM_*` (LLMSettings) in the process
that plans; the settings name the key's environment variable and never hold the key.
"""

from __future__ import annotations

from collections.abc import Callable

from learningflow.agents.offline import OfflineTeam
from learningflow.agents.team import Responder


def _provider_team(kind: str) -> Callable[[], Responder]:
    def build() -> Responder:
        from learningflow.agents.llm import ProviderTeam
        from learningflow.agents.providers import LLMSettings, build_provider

        return ProviderTeam(build_provider(kind, LLMSettings()))

    return build


TEAMS: dict[str, Callable[[], Responder]] = {
    "offline": OfflineTeam,
    "openai": _provider_team("openai"),
    "replay": _provider_team("replay"),
}


def get_team(name: str) -> Responder:
    """The team of this name; ValueError names the valid ones (or what is wrong with the LLM settings)."""
    try:
        build = TEAMS[name]
    except KeyError:
        raise ValueError(f"unknown agent team {name!r}; valid teams: {', '.join(TEAMS)}") from None
    return build()
