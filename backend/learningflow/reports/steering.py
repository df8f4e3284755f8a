"""What the review panel's steering controls show: the 4 x 4 curriculum grid (density x motion) with the
cells trained so far and each cell's recent S / C / TO, this stage's eps, the active reward's components
(for raise / lower / keep), and the agent teams a failed round can be re-planned with."""

from __future__ import annotations

from sqlalchemy import func
from sqlmodel import Session, col, select

from learningflow.agents.registry import TEAMS
from learningflow.reward.components import component_names
from learningflow.rl.schedule import RunSchedule
from learningflow.sim.curriculum import DENSITIES, MOTION_MODES
from learningflow.sim.outcomes import OUTCOMES
from learningflow.store.models import Episode, Run

RECENT_EPISODES = 300  # the window of the run's latest episodes a cell's S / C / TO is computed over


def steering_view(session: Session, run: Run) -> dict:
    """Grid rows (one per density), eps, components and teams for the review panel."""
    since = max(0, run.episodes_done - RECENT_EPISODES)
    counts = session.exec(
        select(Episode.cell, Episode.outcome, func.count())
        .where(Episode.run_id == run.id, col(Episode.index) >= since)
        .group_by(Episode.cell, Episode.outcome)
    ).all()
    trained = set(session.exec(select(Episode.cell).where(Episode.run_id == run.id).distinct()).all())
    recent: dict[str, dict[str, int]] = {}
    for cell, outcome, n in counts:
        recent.setdefault(cell, dict.fromkeys(OUTCOMES, 0))[outcome] = n
    rows = []
    for density in DENSITIES:
        cells = []
        for motion in MOTION_MODES:
            key = f"{density}/{motion}"
            tally = recent.get(key)
            total = sum(tally.values()) if tally else 0
            rates = {o: round(100 * tally[o] / total) for o in OUTCOMES} if total else None
            cells.append({"key": key, "motion": motion, "trained": key in trained, "episodes": total, "rates": rates})
        rows.append({"density": density, "cells": cells})
    schedule = RunSchedule.of(run)
    return {
        "rows": rows,
        "motions": list(MOTION_MODES),
        "window": RECENT_EPISODES,
        "eps": schedule.eps_at(run.stages_done),
        "curriculum": schedule.preset.curriculum,
        "components": component_names(run.active_reward_code),
        "teams": list(TEAMS),
        "team": run.agent_team,
    }
