"""Chart series of a run, aggregated in SQL into at most `max_points` bins of consecutive episodes.

A run of 200,000 episodes reaches the browser as ~1,500 points per curve, not 200,000. Bins have
a fixed width `w` (episode `i` is in bin `i // w`), so the live page can merge streamed episodes
into the last bin exactly as the server would have.
"""

from __future__ import annotations

import json
import math

from sqlalchemy import Integer, case, func, select
from sqlmodel import Session

from learningflow.rl.curriculum import eps_at
from learningflow.store.models import Episode

MAX_POINTS = 1500
COMPONENT_SAMPLES_PER_BIN = 16  # component means use every s-th episode of a wide bin (they are noisy sums)
OUTCOMES = ("success", "collision", "timeout")

_ep = Episode.__table__.c


def bin_width(n_episodes: int, max_points: int = MAX_POINTS) -> int:
    return max(1, math.ceil(n_episodes / max_points))


def component_names(session: Session, run_id: int) -> list[str]:
    """Names of the reward components: taken from the first and last episode of every stage."""
    firsts = (
        select(func.min(_ep.index))
        .where(_ep.run_id == run_id)
        .group_by(_ep.stage_index)
        .union(select(func.max(_ep.index)).where(_ep.run_id == run_id).group_by(_ep.stage_index))
    ).subquery()
    rows = session.connection().execute(
        select(_ep.components).where(_ep.run_id == run_id, _ep.index.in_(select(firsts.c[0])))
    )
    names: set[str] = set()
    for (components,) in rows:
        names.update(json.loads(components) if isinstance(components, str) else components)
    return sorted(names)


def run_series(session: Session, run_id: int, max_points: int = MAX_POINTS) -> dict:
    """Binned curves: counts per outcome, mean return, mean of every component, eps, curriculum timeline."""
    conn = session.connection()
    n, last = conn.execute(select(func.count(), func.max(_ep.index)).where(_ep.run_id == run_id)).one()
    w = bin_width(last + 1 if last is not None else 0, max_points)
    names = component_names(session, run_id) if n else []
    b = (_ep.index / w).cast(Integer) if w > 1 else _ep.index
    outcome_sums = [func.sum(case((_ep.outcome == o, 1), else_=0)) for o in OUTCOMES]
    rows = conn.execute(
        select(b, func.count(), *outcome_sums, func.avg(_ep.ret), func.max(_ep.stage_index))
        .where(_ep.run_id == run_id)
        .group_by(b)
        .order_by(b)
    ).all()
    out: dict = {
        "width": w,
        "episodes": n,
        "last_index": -1 if last is None else last,
        "bin": [r[0] for r in rows],
        "count": [r[1] for r in rows],
    }
    for i, o in enumerate(OUTCOMES):
        out[o] = [r[2 + i] for r in rows]
    out["ret"] = [round(r[5], 4) for r in rows]
    out["stage"] = [r[6] for r in rows]
    out["eps"] = [round(eps_at(r[6]), 4) for r in rows]
    out["components"] = _component_means(conn, run_id, w, names, out["bin"])
    out["timeline"] = _timeline(conn, run_id, w)
    return out


def _component_means(conn, run_id: int, w: int, names: list[str], bins: list[int]) -> dict[str, list]:
    if not names:
        return {}
    stride = max(1, w // COMPONENT_SAMPLES_PER_BIN)
    b = (_ep.index / w).cast(Integer) if w > 1 else _ep.index
    where = [_ep.run_id == run_id] + ([_ep.index % stride == 0] if stride > 1 else [])
    cols = [func.avg(_ep.components[name].as_float()) for name in names]
    means = {r[0]: r[1:] for r in conn.execute(select(b, *cols).where(*where).group_by(b))}
    return {
        name: [None if (v := means.get(k, (None,) * len(names))[j]) is None else round(v, 4) for k in bins]
        for j, name in enumerate(names)
    }


def _timeline(conn, run_id: int, w: int) -> dict:
    """Curriculum cell over episodes: the agents' picks per bin, and the eps-greedy random picks marked."""
    b = (_ep.index / w).cast(Integer) if w > 1 else _ep.index
    rows = conn.execute(
        select(b, _ep.cell, _ep.eps_pick, func.count())
        .where(_ep.run_id == run_id)
        .group_by(b, _ep.cell, _ep.eps_pick)
        .order_by(b)
    ).all()
    return {
        "bin": [r[0] for r in rows],
        "cell": [r[1] for r in rows],
        "eps_pick": [bool(r[2]) for r in rows],
        "count": [r[3] for r in rows],
    }
