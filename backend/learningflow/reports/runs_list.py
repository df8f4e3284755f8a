"""The runs list: search, filters, sort and pages, done in SQL so a list of 10,000 runs stays fast."""

from __future__ import annotations

import json

from sqlalchemy import String, cast, func
from sqlmodel import Session, col, select

from learningflow.schemas import RunQuery
from learningflow.store.models import Run

ORDER = {
    "newest": (col(Run.id).desc(),),
    "oldest": (col(Run.id).asc(),),
    "name": (func.lower(Run.name), col(Run.id).desc()),
    "state": (col(Run.state), col(Run.id).desc()),
}


def find_runs(session: Session, query: RunQuery) -> tuple[list[Run], int]:
    """The runs matching `query` (one page of them when it asks for a page) and how many match in all."""
    where = []
    if query.q.strip():
        where.append(func.lower(Run.name).contains(query.q.strip().lower()))
    for field in ("state", "scenario", "method", "algorithm", "agent_team"):
        if value := getattr(query, field):
            where.append(getattr(Run, field) == value)
    if query.tag.strip():  # the JSON list as text holds "tag" (quoted: a whole tag, not a part of one)
        where.append(cast(Run.tags, String).contains(json.dumps(query.tag.strip())))
    where.append(col(Run.archived).is_(query.archived))
    total = session.exec(select(func.count()).select_from(Run).where(*where)).one()
    rows = select(Run).where(*where).order_by(*ORDER[query.sort])
    if query.page is not None:
        rows = rows.offset((query.page - 1) * query.per_page).limit(query.per_page)
    return list(session.exec(rows).all()), int(total)
