"""Episode rollups: per run, sums over blocks of WIDTH consecutive episodes, kept up to date as episodes are
written, so the chart series of long runs read one row per block instead of every episode.

A block holds counts per outcome, the sum of returns and of every reward component, the episodes per
curriculum cell and eps pick, the largest timestep and, per stage, the largest wall time since the stage
started (the charts' timestep and wall-time axes); they merge exactly into any wider bin (a multiple of WIDTH).
"""

from __future__ import annotations

from collections.abc import Iterable

from sqlalchemy import delete, func, select
from sqlmodel import Session

from learningflow.sim.outcomes import OUTCOMES
from learningflow.store.models import Episode, EpisodeRollup

WIDTH = 100  # episodes per rollup block


def cell_key(cell: str, eps_pick: bool) -> str:
    return f"{cell}|{int(bool(eps_pick))}"


def add(session: Session, run_id: int, episodes: Iterable) -> None:
    """Add freshly written episodes (index, outcome, ret, components, cell, eps_pick, stage_index) to the
    run's blocks; one writer per run (its training stage), in the caller's transaction."""
    by_block: dict[int, list] = {}
    for e in episodes:
        by_block.setdefault(e.index // WIDTH, []).append(e)
    if not by_block:
        return
    existing = {
        r.block: r
        for r in session.execute(
            select(EpisodeRollup).where(
                EpisodeRollup.run_id == run_id,
                EpisodeRollup.block >= min(by_block),
                EpisodeRollup.block <= max(by_block),
            )
        ).scalars()
    }
    for block, rows in by_block.items():
        row = existing.get(block) or EpisodeRollup(run_id=run_id, block=block, sums={})
        sums = {k: dict(v) if isinstance(v, dict) else v for k, v in (row.sums or {}).items()}
        total, n, cells = sums.setdefault("sum", {}), sums.setdefault("n", {}), sums.setdefault("cells", {})
        wall = sums.setdefault("wall", {})
        for e in rows:
            row.count += 1
            if e.outcome in OUTCOMES:
                setattr(row, e.outcome, getattr(row, e.outcome) + 1)
            row.ret_sum += e.ret
            row.stage_max = max(row.stage_max, e.stage_index)
            for name, value in (e.components or {}).items():
                total[name] = total.get(name, 0.0) + float(value)
                n[name] = n.get(name, 0) + 1
            key = cell_key(e.cell, e.eps_pick)
            cells[key] = cells.get(key, 0) + 1
            sums["tmax"] = max(sums.get("tmax", 0), int(e.timestep))
            stage = str(e.stage_index)
            wall[stage] = max(wall.get(stage, 0.0), float(e.wall_time))
        row.sums = sums
        session.add(row)


def rebuild_from(session: Session, run_id: int, first_index: int = 0) -> None:
    """Recompute the blocks from `first_index` on from the stored episodes (a stage rerun, or old runs)."""
    block = first_index // WIDTH
    session.execute(delete(EpisodeRollup).where(EpisodeRollup.run_id == run_id, EpisodeRollup.block >= block))
    session.flush()
    step = 20_000
    start = block * WIDTH
    last = session.execute(select(func.max(Episode.index)).where(Episode.run_id == run_id)).scalar()
    while last is not None and start <= last:
        rows = session.execute(
            select(Episode).where(Episode.run_id == run_id, Episode.index >= start, Episode.index < start + step)
        ).scalars()
        add(session, run_id, list(rows))
        session.flush()
        start += step


def current(sums: dict) -> bool:
    """A block written with every field the series read (older blocks lack the axis fields)."""
    return "tmax" in sums and "wall" in sums


def covered(session: Session, run_id: int) -> int:
    """How many episodes the blocks count (the run's episode count when up to date)."""
    total = select(func.coalesce(func.sum(EpisodeRollup.count), 0)).where(EpisodeRollup.run_id == run_id)
    return session.execute(total).scalar()
