"""`learningflow bench serve`: live-stream latency under load, episode ingestion, and the run page.

- `sse_p99_ms`: 100 SSE clients on one run of a real uvicorn server while episodes are written through
  the worker's own episode sink at 50/s; latency from "about to commit" to "event parsed by a client".
  Every client must receive every episode exactly once (`sse_missed_events`, `sse_duplicate_events`).
- `ingest_episodes_per_s`: the worker's episode sink (episodes + chart rollups + live event, one
  transaction per batch of 10, as StageCallback flushes) writing into PostgreSQL from one process.
- `run_page_ms_200k`: `learningflow.cli.bench_page.run_page_ms_200k()` (the dashboard's own benchmark).

Loopback only (127.0.0.1), bounded (seconds, not minutes) and self-stopping: every process it starts
(uvicorn, a private redis-server) and every PostgreSQL schema it creates is removed at the end.
"""

from __future__ import annotations

import asyncio
import json
import os
import secrets
import shutil
import subprocess
import sys
import tempfile
import time
import uuid
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import httpx

from learningflow.cli.local_processes import PrivateRedis, answers, free_port, stop_processes
from learningflow.sim.outcomes import OUTCOMES

PG_ADMIN_URL = os.environ.get("LEARNINGFLOW_BENCH_PG", "postgresql+psycopg://postgres@127.0.0.1:5432/test")
CLIENTS = 100
RATE = 50.0  # episodes/s written while the clients listen
SECONDS = 10.0  # s of writing
BATCH = 10  # episodes per transaction, as StageCallback flushes them
INGEST_EPISODES = 5000


@contextmanager
def _postgres_schema() -> Iterator[str | None]:
    """A private schema on the local PostgreSQL (dropped afterwards), or None if none answers."""
    if not answers("127.0.0.1", 5432):
        yield None
        return
    import sqlalchemy as sa

    schema = f"lf_bench_{uuid.uuid4().hex[:8]}"
    admin = sa.create_engine(PG_ADMIN_URL)
    with admin.begin() as conn:
        conn.execute(sa.text(f"CREATE SCHEMA {schema}"))
    try:
        yield f"{PG_ADMIN_URL}?options=-csearch_path%3D{schema}"
    finally:
        with admin.begin() as conn:
            conn.execute(sa.text(f"DROP SCHEMA {schema} CASCADE"))
        admin.dispose()


@contextmanager
def _private_redis(workdir: Path) -> Iterator[str | None]:
    """A redis-server of our own on a free loopback port, or None if it is not installed."""
    if shutil.which("redis-server") is None:
        yield None
        return
    redis = PrivateRedis(workdir)
    redis.start()
    try:
        yield redis.url
    finally:
        redis.kill()


@contextmanager
def _pointing_at(data_dir: Path, database_url: str | None, redis_url: str | None) -> Iterator[dict]:
    """Point this process (settings, engines, Redis client) at a throw-away deployment; restore after."""
    from learningflow import events
    from learningflow.auth.settings import get_auth_settings
    from learningflow.settings import get_settings, scoped_environ
    from learningflow.store.db import engine_for

    env = {"LEARNINGFLOW_DATA_DIR": str(data_dir), "LEARNINGFLOW_ADMIN_PASSWORD": secrets.token_urlsafe(16)}
    env |= {"DATABASE_URL": database_url} if database_url else {}
    env |= {"REDIS_URL": redis_url} if redis_url else {}

    def reset() -> None:
        for cache in (get_settings, get_auth_settings, engine_for, events._redis):
            cache.cache_clear()

    with scoped_environ({"DATABASE_URL": None, "REDIS_URL": None, **env}, reset):
        yield env


def _prepare(name: str) -> tuple[int, str]:
    """Migrate, create an admin token and one run in the training state; returns (run id, token)."""
    from sqlmodel import select

    from learningflow.auth.bootstrap import ensure_first_admin
    from learningflow.auth.service import create_token
    from learningflow.cli.embedded import migrate
    from learningflow.sim.scenarios import default_reward_code
    from learningflow.store.db import session_scope
    from learningflow.store.models import Run, RunState, User

    migrate()
    ensure_first_admin(lambda _msg: None)
    with session_scope() as session:
        token = create_token(session, session.exec(select(User)).first(), "bench")[1]
        run = Run(
            name=name,
            scenario="merging",
            total_episodes=1_000_000,
            stage_episodes=100_000,
            state=RunState.training,
            active_reward_code=default_reward_code("merging"),
        )
        session.add(run)
        session.flush()
        return run.id, token


def _records(start: int, n: int) -> list:
    from learningflow.rl.recording import EpisodeRecord

    components = {"progress": 1.0, "speed": 0.5, "headway": 0.0, "success": 10.0, "collision": 0.0}
    return [
        EpisodeRecord(
            index=i,
            outcome=OUTCOMES[i % 3],
            ret=5.0 + (i % 7),
            components=components,
            length=40,
            cell="empty/normal",
            eps_pick=i % 10 == 0,
            timestep=40 * i,
            wall_time=0.02 * i,
        )
        for i in range(start, start + n)
    ]


def _write_paced(sink, total: int, batch: int, rate: float) -> dict[int, float]:
    """Write `total` episodes through the sink at `rate` per second; when each was handed over (perf_counter)."""
    written: dict[int, float] = {}
    t0 = time.perf_counter()
    for start in range(0, total, batch):
        due = t0 + start / rate
        if (wait := due - time.perf_counter()) > 0:
            time.sleep(wait)
        records = _records(start, min(batch, total - start))
        now = time.perf_counter()
        sink(records)
        for r in records:
            written[r.index] = now
    return written


def _writer_process(env: dict, run_id: int, total: int, batch: int, rate: float, out: str) -> None:
    """The worker's side, in a process of its own (as in production): the sink, paced; timestamps to `out`.
    perf_counter is CLOCK_MONOTONIC on Linux, so its readings compare across processes."""
    os.environ.update(env)
    from sqlalchemy import text

    from learningflow import events, runs
    from learningflow.store.db import get_engine

    with get_engine().connect() as conn:  # warm: the worker's connections are long open in production
        conn.execute(text("SELECT 1"))
    events.announce(run_id)  # likewise its Redis connection (a wake-up with nothing new is harmless)
    written = _write_paced(runs.training.episode_sink(run_id, 0, eps=0.0), total, batch, rate)
    Path(out).write_text(json.dumps(written))


def _write_in_child(env: dict, run_id: int, total: int, batch: int, rate: float, out: Path) -> dict[int, float]:
    import multiprocessing

    child = multiprocessing.get_context("spawn").Process(
        target=_writer_process, args=(env, run_id, total, batch, rate, str(out))
    )
    child.start()
    child.join(timeout=total / rate + 60)
    if child.is_alive():
        child.kill()
        raise RuntimeError("the writer process did not finish in time")
    return {int(k): v for k, v in json.loads(out.read_text()).items()}


async def _client(base: str, path: str, token: str, got: dict[int, list[float]], ready: asyncio.Event, n: int):
    """One live page: read the stream and note when each episode arrives."""
    headers = {"Authorization": f"Bearer {token}", "Accept": "text/event-stream"}
    timeout = httpx.Timeout(30, read=None)
    async with (
        httpx.AsyncClient(base_url=base, timeout=timeout) as http,
        http.stream("GET", path, headers=headers) as r,
    ):
        r.raise_for_status()
        ready.set()
        event = ""
        async for line in r.aiter_lines():
            if line.startswith("event:"):
                event = line[6:].strip()
            elif line.startswith("data:") and event == "episodes":
                now = time.perf_counter()
                for episode in json.loads(line[5:])["episodes"]:
                    got.setdefault(episode["index"], []).append(now)
                if len(got) >= n:
                    return


async def _listen(base: str, run_id: int, token: str, clients: int, total: int, start_writer) -> tuple[list, dict]:
    path = f"/api/runs/{run_id}/events?after=0"
    received = [{} for _ in range(clients)]
    ready = [asyncio.Event() for _ in range(clients)]
    tasks = [asyncio.create_task(_client(base, path, token, received[i], ready[i], total)) for i in range(clients)]
    await asyncio.wait_for(asyncio.gather(*(e.wait() for e in ready)), timeout=60)
    await asyncio.sleep(1.0)  # every page connected and idle (its stream loop is waiting) before writing starts
    written = await asyncio.get_running_loop().run_in_executor(None, start_writer)
    done, pending = await asyncio.wait(tasks, timeout=30)  # bounded: a stuck client is counted as missing
    for task in pending:
        task.cancel()
    for task in done:
        if task.exception():
            raise task.exception()
    return received, written


def _percentile(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(q * len(ordered)))]


def measure_sse(clients: int = CLIENTS, rate: float = RATE, seconds: float = SECONDS, batch: int = BATCH) -> dict:
    """Latency and completeness of the live stream with `clients` listeners, written at `rate` episodes/s."""
    from learningflow.cli.embedded import server_command, wait_for_http

    total = int(rate * seconds)
    with (
        tempfile.TemporaryDirectory(prefix="lf-bench-serve-") as tmp,
        _postgres_schema() as pg,
        _private_redis(Path(tmp)) as redis_url,
        _pointing_at(Path(tmp), pg, redis_url) as env,
    ):
        run_id, token = _prepare("sse bench")
        port = free_port()
        log = open(Path(tmp) / "server.log", "w")  # noqa: SIM115 (closed below)
        server = subprocess.Popen(
            server_command("127.0.0.1", port), env={**os.environ, **env}, stdout=log, stderr=subprocess.STDOUT
        )
        try:
            base = f"http://127.0.0.1:{port}"
            wait_for_http(f"{base}/health", timeout_s=60)
            out = Path(tmp) / "written.json"
            received, written = asyncio.run(
                _listen(
                    base, run_id, token, clients, total, lambda: _write_in_child(env, run_id, total, batch, rate, out)
                )
            )
        finally:
            stop_processes([server])
            log.close()
    latencies = [1000 * (t - written[i]) for got in received for i, ts in got.items() for t in ts[:1]]
    missed = sum(total - len(got) for got in received)
    duplicates = sum(len(ts) - 1 for got in received for ts in got.values())
    return {
        "sse_p50_ms": round(_percentile(latencies, 0.50), 1) if latencies else None,
        "sse_p99_ms": round(_percentile(latencies, 0.99), 1) if latencies else None,
        "sse_max_ms": round(max(latencies), 1) if latencies else None,
        "sse_clients": clients,
        "sse_episodes": total,
        "sse_rate_per_s": rate,
        "sse_batch": batch,
        "sse_missed_events": missed,
        "sse_duplicate_events": duplicates,
        "sse_database": "postgresql" if pg else "sqlite",
        "sse_redis": bool(redis_url),
    }


def measure_ingest(episodes: int = INGEST_EPISODES, batch: int = BATCH) -> dict:
    """Episodes per second through the worker's episode sink into PostgreSQL, one process, batches of `batch`."""
    from learningflow import runs

    with (
        tempfile.TemporaryDirectory(prefix="lf-bench-ingest-") as tmp,
        _postgres_schema() as pg,
    ):
        if pg is None:
            return {"ingest_episodes_per_s": None, "ingest_note": "PostgreSQL does not answer on 127.0.0.1:5432"}
        with _pointing_at(Path(tmp), pg, None):
            run_id, _token = _prepare("ingest bench")
            sink = runs.training.episode_sink(run_id, 0, eps=0.0)
            batches = [_records(start, min(batch, episodes - start)) for start in range(0, episodes, batch)]
            t0 = time.perf_counter()
            for records in batches:
                sink(records)
            elapsed = time.perf_counter() - t0
            from sqlmodel import func, select

            from learningflow.store.db import session_scope
            from learningflow.store.models import Episode

            with session_scope() as session:
                stored = session.exec(select(func.count()).select_from(Episode).where(Episode.run_id == run_id)).one()
    assert stored == episodes, f"stored {stored} of {episodes} episodes"
    return {
        "ingest_episodes_per_s": round(episodes / elapsed),
        "ingest_episodes": episodes,
        "ingest_batch": batch,
        "ingest_batches_per_s": round(len(batches) / elapsed, 1),
    }


def run(json_output: bool = False) -> dict:
    """All three figures as a table, or (with --json) one flat JSON object as the last line."""
    from learningflow.cli.bench_page import run_page_ms_200k

    started = time.perf_counter()
    results = {**measure_sse(), **measure_ingest(), "run_page_ms_200k": run_page_ms_200k()}
    results["bench_seconds"] = round(time.perf_counter() - started, 1)
    if json_output:
        print(json.dumps(results), flush=True)
    else:
        width = max(len(k) for k in results)
        for key, value in results.items():
            print(f"{key:<{width}}  {value}")
        print(f"targets: sse_p99_ms < 250 with 0 missed; ingest_episodes_per_s >= 1000 ({sys.platform})")
    return results
