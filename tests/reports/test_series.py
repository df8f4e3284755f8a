"""Chart series: the rollup path (long runs) gives the same bins as aggregating the episodes themselves."""

from __future__ import annotations

import random

import pytest
from learningflow.reports import series
from learningflow.store import rollup
from learningflow.store.db import session_scope
from learningflow.store.models import Episode, EpisodeRollup, Run
from sqlalchemy import delete, insert
from sqlmodel import select

CELLS = ("empty/normal", "low/aggressive", "high/mixed")


def _episodes(run_id: int, n: int, stage_episodes: int) -> list[dict]:
    rng = random.Random(1)
    rows = []
    for i in range(n):
        components = {"progress": rng.random(), "speed": rng.random()}
        if i >= n // 2:
            components["headway"] = -rng.random()  # a later reward version adds a component
        rows.append(
            dict(
                run_id=run_id,
                stage_index=i // stage_episodes,
                index=i,
                outcome=rng.choice(series.OUTCOMES),
                ret=rng.gauss(0, 1),
                components=components,
                length=10,
                cell=rng.choice(CELLS),
                eps_pick=rng.random() < 0.2,
                timestep=10 * i,
                wall_time=0.5 * (i % stage_episodes + 1),  # s since its stage started
            )  # fmt: skip
        )
    return rows


@pytest.fixture
def long_run(data_dir, monkeypatch):
    monkeypatch.setattr(series, "DIRECT_MAX", 500)  # take the rollup path from 500 episodes on
    with session_scope() as session:
        run = Run(name="long", scenario="merging", total_episodes=3000, stage_episodes=700)
        session.add(run)
        session.flush()
        rows = _episodes(run.id, 3000, 700)
        session.execute(insert(Episode), rows)
        for start in range(0, len(rows), 70):  # in batches as training writes them (blocks grow)
            rollup.add(session, run.id, [Episode(**r) for r in rows[start : start + 70]])
            session.flush()
    return run.id, rows


def _expected(rows: list[dict], w: int) -> dict:
    bins: dict[int, list[dict]] = {}
    for r in rows:
        bins.setdefault(r["index"] // w, []).append(r)
    out = {"bin": sorted(bins), "count": [], "success": [], "ret": [], "headway": []}
    for b in out["bin"]:
        eps = bins[b]
        out["count"].append(len(eps))
        out["success"].append(sum(e["outcome"] == "success" for e in eps))
        out["ret"].append(round(sum(e["ret"] for e in eps) / len(eps), 4))
        hw = [e["components"]["headway"] for e in eps if "headway" in e["components"]]
        out["headway"].append(round(sum(hw) / len(hw), 4) if hw else None)
    return out


def test_rollup_bins_equal_direct_aggregation(long_run):
    run_id, rows = long_run
    with session_scope() as session:
        s = series.run_series(session, run_id, max_points=12)  # needs width 250 -> rollup width 300
    assert s["width"] == 300 and s["episodes"] == 3000 and s["last_index"] == 2999
    want = _expected(rows, 300)
    assert s["bin"] == want["bin"] and s["count"] == want["count"] and s["success"] == want["success"]
    assert s["ret"] == pytest.approx(want["ret"], abs=1e-3)
    assert s["components"]["headway"] == pytest.approx(want["headway"], abs=1e-3)
    assert sum(s["timeline"]["count"]) == 3000
    picks = sum(c for c, p in zip(s["timeline"]["count"], s["timeline"]["eps_pick"], strict=True) if p)
    assert picks == sum(r["eps_pick"] for r in rows)
    assert s["stage"][-1] == 4 and s["eps"][0] == pytest.approx(0.3)


def test_direct_path_one_bin_per_episode(data_dir):
    with session_scope() as session:
        run = Run(name="short", scenario="merging", total_episodes=40, stage_episodes=20)
        session.add(run)
        session.flush()
        rows = _episodes(run.id, 40, 20)
        session.execute(insert(Episode), rows)
        s = series.run_series(session, run.id)
    assert s["width"] == 1 and s["bin"] == list(range(40)) and s["count"] == [1] * 40
    assert s["ret"] == pytest.approx([round(r["ret"], 4) for r in rows], abs=1e-4)


def test_rerun_stage_rebuilds_its_blocks_and_stale_rollups_heal(long_run):
    run_id, rows = long_run
    with session_scope() as session:  # a stage rerun: its episodes go, its blocks are recomputed
        session.execute(delete(Episode).where(Episode.run_id == run_id, Episode.stage_index == 4))
        rollup.rebuild_from(session, run_id, 2800)
    with session_scope() as session:
        assert rollup.covered(session, run_id) == 2800
        s = series.run_series(session, run_id, max_points=12)
    assert sum(s["count"]) == 2800 and s["count"] == _expected(rows[:2800], 300)["count"]
    with session_scope() as session:  # rollups missing altogether (a run from before them): rebuilt on view
        rollup.rebuild_from(session, run_id, 10**9)
        session.execute(delete(rollup.EpisodeRollup).where(rollup.EpisodeRollup.run_id == run_id))
    with session_scope() as session:
        assert sum(series.run_series(session, run_id, max_points=12)["count"]) == 2800
        assert rollup.covered(session, run_id) == 2800


def test_timestep_and_wall_axes_equal_on_both_paths(long_run, monkeypatch):
    """Per bin: the timesteps done and the training seconds, stages laid end to end (review time left out)."""
    run_id, rows = long_run
    with session_scope() as session:
        rolled = series.run_series(session, run_id, max_points=12)
        monkeypatch.setattr(series, "DIRECT_MAX", 10_000)
        direct = series.run_series(session, run_id, max_points=10)  # width 300 too, from the episodes
    assert direct["width"] == rolled["width"] == 300
    durations = {}
    for r in rows:
        durations[r["stage_index"]] = max(durations.get(r["stage_index"], 0.0), r["wall_time"])
    offsets = {st: sum(durations[s] for s in durations if s < st) for st in durations}
    want_t = [max(10 * i for i in range(b * 300, b * 300 + 300)) for b in range(10)]
    want_w = [max(offsets[r["stage_index"]] + r["wall_time"] for r in rows[b * 300 : b * 300 + 300]) for b in range(10)]
    for s in (rolled, direct):
        assert s["timestep"] == want_t
        assert s["wall"] == pytest.approx(want_w)
        assert s["stage_offsets"] == {str(k): pytest.approx(v) for k, v in offsets.items()}
    assert offsets[1] == 350.0 and rolled["wall"][-1] == pytest.approx(4 * 350 + 0.5 * (2999 - 2800 + 1))


def test_blocks_without_axis_fields_are_rebuilt(long_run):
    run_id, _ = long_run
    with session_scope() as session:
        for row in session.exec(select(EpisodeRollup).where(EpisodeRollup.run_id == run_id)).all():
            row.sums = {k: v for k, v in row.sums.items() if k not in ("tmax", "wall")}  # as written before
            session.add(row)
    with session_scope() as session:
        s = series.run_series(session, run_id, max_points=12)
    assert s["timestep"][-1] == 29990 and s["wall"][-1] > 0
