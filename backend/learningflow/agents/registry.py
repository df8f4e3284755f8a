"""Agent teams by name, as stored on a run."""

from __future__ import annotations

from learningflow.agents.offline import OfflineTeam
from learningflow.agents.team import Responder

TEAMS = {"offline": OfflineTeam}


def get_team(name: str) -> Responder:
    try:
        return TEAMS[name]()
    except KeyError:
        raise ValueError(f"unknown agent team {name!r}; valid teams: {', '.join(TEAMS)}") from None
