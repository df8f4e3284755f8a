"""A reviewer's preferences between two recorded episodes of a run: stored with who and when, and, between two
reward candidates' episodes of a pending proposal, ranking the candidates ahead of the automatic score (the
most preferred candidate becomes the proposed reward). REvolve gathers such comparisons offline; here live."""

from __future__ import annotations

from collections import Counter

from sqlmodel import Session, select

from learningflow import events
from learningflow.runs.errors import Invalid, WorkflowError, get_row, get_run
from learningflow.schemas import PreferenceCreate
from learningflow.store.db import session_scope
from learningflow.store.models import Preference, Proposal, ProposalStatus, Replay


def record_preference(run_id: int, body: PreferenceCreate, actor: str) -> Preference:
    """Store one preference (both episodes must be this run's); re-rank a pending proposal's candidates."""
    with session_scope() as session:
        get_run(session, run_id)
        better, worse = (
            _replay_of(session, run_id, body.better, "better"),
            _replay_of(session, run_id, body.worse, "worse"),
        )
        preference = Preference(
            run_id=run_id, better_id=better.id, worse_id=worse.id, tags=body.tags, comment=body.comment, actor=actor
        )
        session.add(preference)
        session.flush()
        if better.proposal_id is not None and better.proposal_id == worse.proposal_id:
            rerank(session, session.get(Proposal, better.proposal_id))
        events.record(session, run_id, "preference", {"preference_id": preference.id, "actor": actor})
        session.refresh(preference)
    events.announce(run_id)
    return preference


def _replay_of(session: Session, run_id: int, replay_id: int, field: str) -> Replay:
    try:
        replay = get_row(session, Replay, replay_id, "replay")
    except WorkflowError:
        raise Invalid(f"replay {replay_id} does not exist; record the episode first", field) from None
    if replay.run_id != run_id:
        raise Invalid(f"replay {replay_id} is an episode of run {replay.run_id}, not of run {run_id}", field)
    return replay


def candidate_votes(session: Session, proposal_id: int) -> Counter:
    """Per reward candidate of a proposal: preferences won minus lost against its other candidates."""
    replays = {r.id: r.candidate for r in session.exec(select(Replay).where(Replay.proposal_id == proposal_id)).all()}
    votes: Counter = Counter()
    for p in session.exec(select(Preference).where(Preference.better_id.in_(replays))).all():  # type: ignore[attr-defined]
        if p.worse_id in replays and replays[p.better_id] != replays[p.worse_id]:
            votes[replays[p.better_id]] += 1
            votes[replays[p.worse_id]] -= 1
    return votes


def rerank(session: Session, proposal: Proposal) -> None:
    """Rank a pending proposal's valid candidates by the reviewer's votes, then by the automatic score; the
    first is the proposed reward. A decided proposal keeps its ranking (the preference is stored all the same)."""
    if proposal.status != ProposalStatus.pending:
        return
    votes = candidate_votes(session, proposal.id)
    candidates = [dict(c) for c in proposal.candidates]
    valid = [c for c in candidates if not c.get("error")]
    score = lambda c: (c.get("evaluation") or {}).get("score") or 0.0  # noqa: E731 (the automatic score)
    order = sorted(valid, key=lambda c: (-votes[c["index"]], -score(c), c["index"]))
    for rank, c in enumerate(order, start=1):
        c["rank"], c["votes"] = rank, votes[c["index"]]
    proposal.candidates = candidates  # a new list: the JSON column is written
    if order:
        proposal.reward_code = order[0]["code"]
    session.add(proposal)
    events.record(session, proposal.run_id, "proposal", {"proposal_id": proposal.id, "status": proposal.status})
