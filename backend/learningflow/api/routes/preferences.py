"""JSON API for a reviewer's preferences between two recorded episodes of a run."""

from __future__ import annotations

from fastapi import APIRouter
from sqlmodel import Session, select

from learningflow import runs
from learningflow.api.deps import ActorDep, SessionDep
from learningflow.api.routes.reports import replay_view
from learningflow.runs.preferences import record_preference
from learningflow.schemas import PreferenceCreate, PreferenceView
from learningflow.store.models import Preference, Replay

router = APIRouter(tags=["preferences"])


def preference_view(session: Session, p: Preference) -> dict:
    return {
        "id": p.id,
        "run_id": p.run_id,
        "better": replay_view(session.get(Replay, p.better_id)),
        "worse": replay_view(session.get(Replay, p.worse_id)),
        "tags": list(p.tags),
        "comment": p.comment,
        "actor": p.actor,
        "created_at": p.created_at.isoformat(),
    }


def run_preferences(session: Session, run_id: int) -> list[dict]:
    rows = session.exec(select(Preference).where(Preference.run_id == run_id).order_by(Preference.id)).all()
    return [preference_view(session, p) for p in rows]


@router.get("/api/runs/{run_id}/preferences", response_model=list[PreferenceView])
def list_preferences(run_id: int, session: SessionDep) -> list[dict]:
    runs.get_run(session, run_id)
    return run_preferences(session, run_id)


@router.post("/api/runs/{run_id}/preferences", status_code=201, response_model=PreferenceView)
def create_preference(run_id: int, body: PreferenceCreate, actor: ActorDep, session: SessionDep) -> dict:
    """Store which of two of the run's recorded episodes is better; between two reward candidates' episodes of
    a pending proposal it re-ranks the candidates (the reviewer's votes first, then the automatic score)."""
    preference = record_preference(run_id, body, actor)
    return preference_view(session, session.get(Preference, preference.id))
