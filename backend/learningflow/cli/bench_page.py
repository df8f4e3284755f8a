"""`run_page_ms_200k`: how long the run page of a 200,000-episode run takes to render (binned charts inline);
`cold_run_page_ms`, `cold_compare_page_ms`, `run_page_bytes`: a first load in headless Chromium with an empty
cache, until the charts have drawn, and the bytes that came over the wire for it.

Builds a throw-away SQLite database with one finished run of `n_episodes` synthetic episodes, times
GET /runs/{id} in-process (the whole FastAPI stack: auth, queries, aggregation, template), then serves the same
app with uvicorn on a free port for the browser.
"""

from __future__ import annotations

import json
import os
import random
import statistics
import tempfile
import time
from contextlib import contextmanager
from pathlib import Path
from types import SimpleNamespace

from learningflow.sim.outcomes import OUTCOMES

COMPONENTS = ("progress", "speed", "headway", "lane_change", "success", "collision", "timeout")
CELLS = ("empty/normal", "low/normal", "medium/aggressive", "high/mixed")


@contextmanager
def _fresh_data_dir(path: Path):
    """Point settings and engines at `path` for the duration, then restore the caller's."""
    from learningflow.settings import get_settings, scoped_environ
    from learningflow.store.db import engine_for

    def reset() -> None:
        get_settings.cache_clear()
        engine_for.cache_clear()

    with scoped_environ({"LEARNINGFLOW_DATA_DIR": str(path), "DATABASE_URL": None, "REDIS_URL": None}, reset):
        yield


def _seed(n_episodes: int, stage_episodes: int) -> tuple[int, str]:
    """One done run with n synthetic episodes; returns (run id, an API token of an admin)."""
    from sqlalchemy import insert

    from learningflow.auth.bootstrap import ensure_first_admin
    from learningflow.auth.service import create_token
    from learningflow.sim.scenarios import default_reward_code
    from learningflow.store import rollup
    from learningflow.store.db import session_scope
    from learningflow.store.models import Episode, Run, RunState, User

    rng = random.Random(0)
    with session_scope() as session:
        run = Run(
            name="200k episodes",
            scenario="merging",
            total_episodes=n_episodes,
            stage_episodes=stage_episodes,
            state=RunState.done,
            episodes_done=n_episodes,
            stages_done=n_episodes // stage_episodes,
            active_reward_code=default_reward_code("merging"),
        )
        session.add(run)
        session.flush()
        run_id = run.id
    rows = []
    for i in range(n_episodes):
        outcome = rng.choices(OUTCOMES, (0.2 + 0.7 * i / n_episodes, 0.2, 0.1))[0]
        rows.append(
            {
                "run_id": run_id,
                "stage_index": i // stage_episodes,
                "index": i,
                "outcome": outcome,
                "ret": rng.gauss(5.0, 2.0),
                "components": {name: rng.random() for name in COMPONENTS},
                "length": 40,
                "cell": rng.choice(CELLS),
                "eps_pick": rng.random() < 0.1,
                "timestep": 40 * i,
                "wall_time": 0.5 * (i % stage_episodes),
            }
        )
    with session_scope() as session:
        for start in range(0, n_episodes, 20_000):
            session.execute(insert(Episode), rows[start : start + 20_000])
        # the rollups the worker's episode sink keeps, computed the same way (reports.rollup)
        rollup.add(session, run_id, [SimpleNamespace(**r) for r in rows])
    ensure_first_admin(lambda _msg: None)
    with session_scope() as session:
        from sqlmodel import select

        admin = session.exec(select(User)).first()
        token = create_token(session, admin, "bench")[1]
    return run_id, token


RUNS_LISTED = 10_000  # runs in the database for the runs-list timing (the page shows 50 at a time)
CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking"]
CHARTS_DRAWN = "(sel) => !!document.querySelector(sel + ' .main-svg')"  # plotly has drawn this (the last) chart


@contextmanager
def _served(app):
    """The app on uvicorn in a background thread, on a free loopback port; yields its base URL."""
    import threading

    import uvicorn

    from learningflow.cli.local_processes import free_port

    port = free_port()
    server = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=port, log_level="warning"))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    while not server.started:
        time.sleep(0.05)
    try:
        yield f"http://127.0.0.1:{port}"
    finally:
        server.should_exit = True
        thread.join(timeout=10)


def cold_loads(base: str, token: str, pages: dict[str, tuple[str, str]], repeats: int = 3) -> dict:
    """Median ms of each page's first load (a fresh browser context: empty cache) until `selector`'s chart
    is drawn, and the encoded bytes of the run page's load (CDP Network.loadingFinished)."""
    from playwright.sync_api import sync_playwright

    figures: dict[str, float] = {}
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        for key, (path, selector) in pages.items():
            times, wire = [], []
            for _ in range(repeats):
                context = browser.new_context(extra_http_headers={"Authorization": f"Bearer {token}"})
                page = context.new_page()
                cdp = context.new_cdp_session(page)
                cdp.send("Network.enable")
                received: list[float] = []
                cdp.on("Network.loadingFinished", lambda e, r=received: r.append(e["encodedDataLength"]))
                t0 = time.perf_counter()
                page.goto(base + path, wait_until="commit")
                page.wait_for_function(CHARTS_DRAWN, arg=selector, timeout=60_000)
                times.append(1000 * (time.perf_counter() - t0))
                page.wait_for_load_state("networkidle")
                wire.append(sum(received))
                context.close()
            figures[key] = round(statistics.median(times), 1)
            figures[key.replace("_ms", "_bytes").replace("cold_", "")] = int(statistics.median(wire))
        browser.close()
    return figures


def measure_run_page(n_episodes: int = 200_000, repeats: int = 5, browser: bool = True) -> dict:
    """Cold and warm render times (ms) of the run page, its size, and the points per curve."""
    from fastapi.testclient import TestClient

    from learningflow.cli.embedded import migrate

    with tempfile.TemporaryDirectory(prefix="lf-bench-page-") as tmp, _fresh_data_dir(Path(tmp)):
        os.environ.setdefault("LEARNINGFLOW_ADMIN_PASSWORD", "bench-only-password")
        migrate()
        run_id, token = _seed(n_episodes, stage_episodes=1000)
        from learningflow.api.app import create_app

        with TestClient(create_app(), headers={"Authorization": f"Bearer {token}"}) as client:
            times = []
            for _ in range(repeats + 1):
                t0 = time.perf_counter()
                response = client.get(f"/runs/{run_id}")
                times.append(1000 * (time.perf_counter() - t0))
                response.raise_for_status()
            series = client.get(f"/api/runs/{run_id}/series").json()
            _seed_runs(RUNS_LISTED - 1)
            listing = runs_list_ms(client, RUNS_LISTED)
        loads = {}
        if browser:
            with _served(create_app()) as base:
                pages = {
                    "cold_run_page_ms": (f"/runs/{run_id}", "#chart-eps"),  # drawn last of the five
                    "cold_compare_page_ms": (f"/compare?runs={run_id}", "#compare-return"),
                }
                loads = cold_loads(base, token, pages)
                loads.pop("compare_page_bytes")
    return {
        **loads,
        **listing,
        "run_page_ms_200k": round(times[0], 1),
        "run_page_ms_200k_warm_median": round(statistics.median(times[1:]), 1),
        "run_page_kib": round(len(response.content) / 1024, 1),
        "run_page_points_per_curve": len(series["bin"]),
        "run_page_episodes": n_episodes,
    }


def _seed_runs(n: int) -> None:
    """n more finished runs (names, scenarios, methods spread), for the runs-list timing."""
    from sqlalchemy import insert

    from learningflow.store.db import session_scope
    from learningflow.store.models import Run

    methods = ("vanilla", "learningflow", "learningflow_no_analysis")
    rows = [
        Run(
            name=f"bench run {i}",
            scenario=("merging", "overtaking")[i % 2],
            method=methods[i % 3],
            state="done",
            total_episodes=100,
            stage_episodes=100,
            episodes_done=100,
            active_reward_code="",
        ).model_dump(exclude={"id"})  # every column's default filled in, as the ORM would
        for i in range(n)
    ]
    with session_scope() as session:
        session.execute(insert(Run), rows)


def runs_list_ms(client, n_runs: int, repeats: int = 3) -> dict:
    """Median ms of the runs list page (first page of 50) and of a filtered search, over `n_runs` runs."""
    timings = {}
    for key, path in (("runs_list_ms_10k", "/"), ("runs_search_ms_10k", "/?q=run+99&method=vanilla&sort=name")):
        times = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            client.get(path).raise_for_status()
            times.append(1000 * (time.perf_counter() - t0))
        timings[key] = round(statistics.median(times), 1)
    return {**timings, "runs_listed": n_runs}


def run_page_ms_200k() -> float:
    """The headline number for `learningflow bench serve`: first render of a 200k-episode run page, in ms."""
    return measure_run_page(browser=False)["run_page_ms_200k"]


def run(json_output: bool = False) -> dict:
    """`learningflow bench page`: the measurement as a table, or one flat JSON line with --json."""
    result = measure_run_page()
    if json_output:
        print(json.dumps(result))
    else:
        for key, value in result.items():
            print(f"{key:32} {value}")
    return result
