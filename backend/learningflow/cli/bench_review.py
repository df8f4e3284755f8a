"""`edit_check_ms_p50`, `approve_edit_ms_p50`: how long a reviewer waits for an edit check and for approving an
edited reward over HTTP (a real uvicorn server, a 20-line reward), with the warm dry-run pool, and the same edit
check with every child started cold in the same invocation (`edit_check_cold_ms_p50`, `warm_speedup`)."""

from __future__ import annotations

import os
import statistics
import tempfile
import time
from pathlib import Path

REPEATS = 9


def _waiting_proposals(n: int) -> list[int]:
    """n runs each waiting for review of a pending proposal (as a planning round leaves them)."""
    from learningflow import runs
    from learningflow.schemas import RunCreate
    from learningflow.store.db import session_scope
    from learningflow.store.models import Proposal, Run, RunState

    class _Nowhere:  # the bench has no worker: follow-up work is dropped
        def plan(self, run_id: int, delay_s: float = 0.0) -> None: ...

        def train(self, run_id: int, stage_index: int) -> None: ...

    ids = []
    for _ in range(n):
        run = runs.create_run(RunCreate(total_episodes=4, stage_episodes=2), _Nowhere())
        with session_scope() as session:
            row = session.get(Run, run.id)
            proposal = Proposal(
                run_id=run.id,
                stage_index=0,
                team_label="bench",
                curriculum_cell="empty/normal",
                curriculum_analysis="",
                curriculum_rationale="",
                reward_analysis="",
                reward_code=row.active_reward_code,
                base_reward_code=row.active_reward_code,
            )
            session.add(proposal)
            runs.set_state(session, row, RunState.awaiting_review)
            session.flush()
            ids.append(proposal.id)
    return ids


def _p50(fn, items, pause_s: float = 0.0) -> float:
    """Median ms of fn(item) over the items; `pause_s` after each (not timed) stands for a reviewer reading."""
    times = []
    for item in items:
        t0 = time.perf_counter()
        fn(item)
        times.append(1000 * (time.perf_counter() - t0))
        time.sleep(pause_s)
    return round(statistics.median(times), 1)


def measure() -> dict:
    import httpx

    from learningflow.auth.bootstrap import ensure_first_admin
    from learningflow.auth.service import create_token
    from learningflow.cli.bench_page import _fresh_data_dir, _served
    from learningflow.cli.embedded import migrate
    from learningflow.reward.check import dry_run_pool
    from learningflow.sim.scenarios import default_reward_code
    from learningflow.store.db import session_scope
    from learningflow.store.models import User

    edited = default_reward_code("merging").replace("success = 10.0", "success = 12.0")  # 20 lines
    with tempfile.TemporaryDirectory(prefix="lf-bench-review-") as tmp, _fresh_data_dir(Path(tmp)):
        os.environ.setdefault("LEARNINGFLOW_ADMIN_PASSWORD", "bench-only-password")
        migrate()
        ensure_first_admin(lambda _msg: None)
        with session_scope() as session:
            from sqlmodel import select

            token = create_token(session, session.exec(select(User)).first(), "bench")[1]
        proposals = _waiting_proposals(REPEATS)
        from learningflow.api.app import create_app

        with (
            _served(create_app()) as base,
            httpx.Client(base_url=base, headers={"Authorization": f"Bearer {token}"}, timeout=60) as http,
        ):

            def check(pid: int) -> None:
                assert http.post(f"/api/proposals/{pid}/validate", json={"reward_code": edited}).json()["ok"]

            def approve(pid: int) -> None:
                http.post(f"/api/proposals/{pid}/approve", json={"reward_code": edited}).raise_for_status()

            pool = dry_run_pool()
            pool.fill()
            time.sleep(1.0)  # the warm children finish their imports, as they have long before a reviewer clicks
            check(proposals[0])  # the server's first request (recorded states cached from then on)
            warm = _p50(check, proposals, pause_s=0.5)
            approved = _p50(approve, proposals, pause_s=0.5)
            size, pool.size = pool.size, 0  # the same checks with a cold child each
            for proc in pool._ready:
                proc.kill()
            pool._ready.clear()
            cold = _p50(check, proposals)
            pool.size = size
    return {
        "edit_check_ms_p50": warm,
        "approve_edit_ms_p50": approved,
        "edit_check_cold_ms_p50": cold,
        "warm_speedup": round(cold / max(warm, 1e-3), 2),
        "review_repeats": REPEATS,
    }
