"""Chart series of a run in at most `max_points` bins of consecutive episodes.

A run of 200,000 episodes reaches the browser as ~1,500 points per curve, not 200,000. Bins have a
fixed width `w` (episode `i` is in bin `i // w`), so the live page merges streamed episodes into the
last bin exactly as the server would. Short runs are aggregated straight from the episodes; long runs
from the rollup blocks (`reports.rollup`), with `w` a multiple of the block width.
"""

from __future__ import annotations

import json
import math

from sqlalchemy import Integer, case, func, select
from sqlmodel import Session
from sqlmodel import select as rows_of

from learningflow.rl.schedule import RunSchedule
from learningflow.sim.outcomes import OUTCOMES
from learningflow.store import rollup
from learningflow.store.models import Episode, EpisodeRollup, Run

MAX_POINTS = 1500
DIRECT_MAX = 20_000  # up to this many episodes, aggregate the episodes themselves

_ep = Episode.__table__.c
_ro = EpisodeRollup.__table__.c


def bin_width(n_episodes: int, max_points: int = MAX_POINTS) -> int:
    return max(1, math.ceil(n_episodes / max_points))


def run_series(session: Session, run_id: int, max_points: int = MAX_POINTS) -> dict:
    """Binned curves: counts per outcome, mean return, mean of every component, eps, curriculum timeline; and
    the stage marks the charts draw."""
    return {**_binned(session, run_id, max_points), "marks": stage_marks(session, run_id)}


def _binned(session: Session, run_id: int, max_points: int) -> dict:
    run = session.get(Run, run_id)
    eps_of = RunSchedule.of(run).eps_at  # the schedule is validated once, not per bin

    conn = session.connection()
    n, last = conn.execute(select(func.count(), func.max(_ep.index)).where(_ep.run_id == run_id)).one()
    need = bin_width(last + 1 if last is not None else 0, max_points)
    if n <= DIRECT_MAX or need <= 1:
        offsets = stage_offsets(
            dict(
                conn.execute(
                    select(_ep.stage_index, func.max(_ep.wall_time))
                    .where(_ep.run_id == run_id)
                    .group_by(_ep.stage_index)
                ).all()
            )
        )
        names, rows = _from_episodes(session, run_id, need, offsets)
        return _merge(rows, names, need, n, last, eps_of, offsets)
    # Blocks are written in episode order: if any block predates the axis fields, the first one does.
    stale = conn.execute(select(_ro.sums).where(_ro.run_id == run_id).order_by(_ro.block).limit(1)).scalar()
    if rollup.covered(session, run_id) != n or not rollup.current(_json(stale)):
        rollup.rebuild_from(session, run_id, 0)  # before rollups (or their axis fields), or interrupted: once
        session.commit()
    w = math.ceil(need / rollup.WIDTH) * rollup.WIDTH
    names, rows, offsets = _from_rollup(session, run_id, w // rollup.WIDTH)
    return _merge(rows, names, w, n, last, eps_of, offsets)


def stage_offsets(durations: dict[int, float]) -> dict[int, float]:
    """Each stage's start on the run's training-time axis: the summed wall times of the stages before it
    (a stage's duration is its last episode's wall time; time spent in review is not on the axis)."""
    offsets, t = {}, 0.0
    for stage in sorted(durations):
        offsets[stage] = t
        t += float(durations[stage] or 0.0)
    return offsets


def stage_marks(session: Session, run_id: int) -> list[dict]:
    """Each started stage's first episode, its proposal, and whether it trained a new reward (the charts draw a
    line at every stage boundary, a solid one where the reward was revised; hovering names the proposal)."""
    from learningflow.reward import code_hash
    from learningflow.runs.memory import approval_of
    from learningflow.store.models import Stage

    schedule = RunSchedule.of(session.get(Run, run_id))
    marks, previous = [], None
    for stage in session.exec(rows_of(Stage).where(Stage.run_id == run_id).order_by(Stage.index)).all():
        approval = approval_of(session, stage.proposal_id)
        digest = code_hash(approval.final_code) if approval else previous
        marks.append(
            {
                "stage_index": stage.index,
                "first_episode": schedule.first_episode(stage.index),
                "proposal_id": stage.proposal_id,
                "reward_revised": previous is not None and digest != previous,
                "cell": (approval.final_cell if approval else "") or "",
            }
        )
        previous = digest
    return marks


def _from_episodes(session: Session, run_id: int, w: int, offsets: dict[int, float]) -> tuple[list[str], list]:
    conn = session.connection()
    b = (_ep.index / w).cast(Integer) if w > 1 else _ep.index
    names: set[str] = set()
    for (components,) in conn.execute(select(_ep.components).where(_ep.run_id == run_id)):
        names.update(json.loads(components) if isinstance(components, str) else components)
    ordered = sorted(names)
    outcome_sums = [func.sum(case((_ep.outcome == o, 1), else_=0)) for o in OUTCOMES]
    value = {name: _ep.components[name].as_float() for name in ordered}
    offset = case(*[(_ep.stage_index == st, off) for st, off in offsets.items()], else_=0.0) if offsets else 0.0
    rows = conn.execute(
        select(
            b,
            _ep.cell,
            _ep.eps_pick,
            func.count(),
            func.count(),
            *outcome_sums,
            func.sum(_ep.ret),
            func.max(_ep.stage_index),
            *[func.sum(value[name]) for name in ordered],
            *[func.count(value[name]) for name in ordered],
            func.max(_ep.timestep),
            func.max(_ep.wall_time + offset),
        )
        .where(_ep.run_id == run_id)
        .group_by(b, _ep.cell, _ep.eps_pick)
        .order_by(b)
    ).all()
    return ordered, rows


def _from_rollup(session: Session, run_id: int, blocks_per_bin: int) -> tuple[list[str], list, dict[int, float]]:
    conn = session.connection()
    raw = conn.execute(
        select(_ro.block, _ro.count, _ro.success, _ro.collision, _ro.timeout, _ro.ret_sum, _ro.stage_max, _ro.sums)
        .where(_ro.run_id == run_id)
        .order_by(_ro.block)
    ).all()
    decoded = [(r, _json(r[7])) for r in raw]
    names = sorted({name for _, sums in decoded for name in sums.get("sum", {})})
    k = len(names)
    durations: dict[int, float] = {}
    for _, sums in decoded:
        for stage, wall in sums.get("wall", {}).items():
            durations[int(stage)] = max(durations.get(int(stage), 0.0), wall)
    offsets = stage_offsets(durations)
    rows = []
    bins: dict[int, list] = {}
    cells: dict[int, dict[str, int]] = {}
    for r, sums in decoded:
        b = r[0] // blocks_per_bin
        acc = bins.get(b)
        if acc is None:
            acc = bins[b] = [0, 0, 0, 0, 0.0, 0] + [0.0] * k + [0] * k + [0, 0.0]
            cells[b] = {}
        for i in range(4):
            acc[i] += r[1 + i]
        acc[4] += r[5]
        acc[5] = max(acc[5], r[6])
        total, n = sums.get("sum", {}), sums.get("n", {})
        for j, name in enumerate(names):
            acc[6 + j] += total.get(name, 0.0)
            acc[6 + k + j] += n.get(name, 0)
        for key, count in sums.get("cells", {}).items():
            cells[b][key] = cells[b].get(key, 0) + count
        acc[-2] = max(acc[-2], sums.get("tmax", 0))
        acc[-1] = max([acc[-1]] + [offsets[int(st)] + wall for st, wall in sums.get("wall", {}).items()])
    for b, acc in bins.items():
        # The bin's totals ride on its first (cell, eps pick) group; the others only feed the timeline.
        groups = sorted(cells[b].items()) or [("|0", 0)]
        for g, (key, count) in enumerate(groups):
            cell, _, pick = key.rpartition("|")
            if g == 0:
                rows.append((b, cell, pick == "1", count, acc[0], *acc[1:]))
            else:
                rows.append((b, cell, pick == "1", count, 0, 0, 0, 0, 0.0, acc[5], *([0.0] * k), *([0] * k), 0, 0.0))
    return names, rows, offsets


def _json(value) -> dict:
    return json.loads(value) if isinstance(value, str) else (value or {})


def _merge(rows, names: list[str], w: int, n: int, last: int | None, eps_of, offsets: dict[int, float]) -> dict:
    """Fold (bin, cell, eps pick, group episodes, bin episodes, S, C, TO, return sum, stage, component sums,
    component counts, max timestep, max training time) rows into bins, and keep the (bin, cell, eps pick)
    groups as the curriculum timeline."""
    k = len(names)
    out: dict = {"width": w, "episodes": n, "last_index": -1 if last is None else last, "bin": [], "count": []}
    for o in OUTCOMES:
        out[o] = []
    ret_sum, stage, comp_sum, comp_n = [], [], [[] for _ in names], [[] for _ in names]
    timestep, wall = [], []
    timeline: dict = {"bin": [], "cell": [], "eps_pick": [], "count": []}
    for r in rows:
        bin_ = r[0]
        timeline["bin"].append(bin_)
        timeline["cell"].append(r[1])
        timeline["eps_pick"].append(bool(r[2]))
        timeline["count"].append(r[3])
        if not out["bin"] or out["bin"][-1] != bin_:
            out["bin"].append(bin_)
            out["count"].append(0)
            for o in OUTCOMES:
                out[o].append(0)
            ret_sum.append(0.0)
            stage.append(0)
            timestep.append(0)
            wall.append(0.0)
            for j in range(k):
                comp_sum[j].append(0.0)
                comp_n[j].append(0)
        out["count"][-1] += r[4]
        for i, o in enumerate(OUTCOMES):
            out[o][-1] += r[5 + i]
        ret_sum[-1] += r[8]
        stage[-1] = max(stage[-1], r[9])
        for j in range(k):
            comp_sum[j][-1] += r[10 + j] or 0.0
            comp_n[j][-1] += r[10 + k + j] or 0
        timestep[-1] = max(timestep[-1], int(r[10 + 2 * k] or 0))
        wall[-1] = max(wall[-1], float(r[11 + 2 * k] or 0.0))
    out["ret"] = [round(t / c, 4) for t, c in zip(ret_sum, out["count"], strict=True)]
    out["stage"] = stage
    out["eps"] = [round(eps_of(st), 4) for st in stage]
    out["components"] = {
        name: [round(t / c, 4) if c else None for t, c in zip(comp_sum[j], comp_n[j], strict=True)]
        for j, name in enumerate(names)
    }
    out["timeline"] = timeline
    out["timestep"] = timestep
    out["wall"] = [round(t, 2) for t in wall]
    out["stage_offsets"] = {str(st): round(off, 2) for st, off in offsets.items()}
    return out
