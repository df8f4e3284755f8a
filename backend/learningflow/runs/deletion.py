"""Delete an ended run with everything it owns: its rows (episodes, chart sums, events, proposals, decisions,
agent calls, stages, checkpoints, evaluations, replays, preferences) in one transaction, then its files."""

from __future__ import annotations

import shutil

from sqlmodel import delete

from learningflow.runs.errors import Conflict, get_run
from learningflow.runs.state import TERMINAL_STATES
from learningflow.settings import get_settings
from learningflow.store.db import session_scope
from learningflow.store.models import (
    AgentCall,
    Checkpoint,
    Decision,
    Episode,
    EpisodeRollup,
    Evaluation,
    Preference,
    Proposal,
    Replay,
    RunEvent,
    Stage,
)

# children before parents (foreign keys): preferences point at replays, replays and stages at proposals
OWNED = (
    Preference,
    Replay,
    Episode,
    EpisodeRollup,
    RunEvent,
    AgentCall,
    Decision,
    Stage,
    Checkpoint,
    Evaluation,
    Proposal,
)


def delete_run(run_id: int) -> None:
    """Remove an ended run that belongs to no experiment; a living one must be stopped first (409)."""
    with session_scope() as session:
        run = get_run(session, run_id)
        if run.state not in TERMINAL_STATES:
            raise Conflict(f"run {run_id} is {run.state.replace('_', ' ')}; stop it first, then delete it")
        if run.experiment_id is not None:
            raise Conflict(f"run {run_id} belongs to experiment {run.experiment_id}, whose table counts it; it is kept")
        for table in OWNED:
            session.exec(delete(table).where(table.run_id == run_id))
        session.delete(run)
    shutil.rmtree(get_settings().checkpoints_dir / f"run{run_id}", ignore_errors=True)  # checkpoints, candidates
