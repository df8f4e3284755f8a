"""Embedded mode: migrate, start a local Celery worker and the web server, create a demo run."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import httpx

from learningflow.cli.local_processes import stop_processes
from learningflow.settings import get_settings


def migrate() -> None:
    """Apply the Alembic migrations to the configured database."""
    from alembic import command
    from alembic.config import Config

    from learningflow.settings import REPO_ROOT

    command.upgrade(Config(str(REPO_ROOT / "alembic.ini")), "head")


def worker_command(concurrency: int = 2) -> list[str]:
    # Threads pool: SubprocVecEnv children are not allowed under prefork's daemonic processes.
    return [
        sys.executable,
        "-m",
        "celery",
        "-A",
        "learningflow_worker.app:celery_app",
        "worker",
        "--pool=threads",
        f"--concurrency={concurrency}",
        "--loglevel=INFO",
        "--without-gossip",
        "--without-mingle",
        "--without-heartbeat",
    ]


def server_command(host: str, port: int) -> list[str]:
    """uvicorn serving the app; forwarded headers are believed only from LEARNINGFLOW_TRUSTED_PROXIES."""
    from learningflow.auth.settings import get_auth_settings

    proxies = get_auth_settings().trusted_proxies.strip()
    forwarded = ["--proxy-headers", f"--forwarded-allow-ips={proxies}"] if proxies else ["--no-proxy-headers"]
    return [
        sys.executable,
        "-m",
        "uvicorn",
        "learningflow.api.app:create_app",
        "--factory",
        "--host",
        host,
        "--port",
        str(port),
        *forwarded,
    ]


def wait_for_http(url: str, timeout_s: float = 60.0) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        try:
            if httpx.get(url, timeout=2).status_code == 200:
                return
        except httpx.HTTPError:
            pass
        time.sleep(0.3)
    raise RuntimeError(f"{url} did not answer within {timeout_s:.0f} s")


def create_demo_run(payload: dict):
    """Create the demo run in this process (the API would need a login)."""
    from learningflow import runs
    from learningflow.queue import CeleryDispatcher
    from learningflow.schemas import RunCreate

    return runs.create_run(RunCreate.model_validate(payload), CeleryDispatcher())


def run_embedded(
    host: str, port: int, demo: bool, demo_episodes: int, stage_episodes: int, reward_interval: int
) -> None:
    """Start worker + server as children; Ctrl-C (or SIGTERM) stops both cleanly."""
    settings = get_settings()
    settings.data_dir.mkdir(parents=True, exist_ok=True)
    migrate()
    from learningflow.auth.bootstrap import ensure_first_admin

    ensure_first_admin()  # random password printed once, or LEARNINGFLOW_ADMIN_PASSWORD
    env = {**os.environ, "LEARNINGFLOW_DATA_DIR": str(settings.data_dir)}
    # Own sessions: a terminal Ctrl-C reaches only us, and we stop each child exactly once.
    children = [
        subprocess.Popen(worker_command(), env=env, start_new_session=True),
        subprocess.Popen(server_command(host, port), env=env, start_new_session=True),
    ]
    base = f"http://{host}:{port}"

    def stop(*_args) -> None:
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # a second Ctrl-C must not interrupt the shutdown
        stop_processes(children, timeout_s=30)
        print("LearningFlow Studio stopped.", flush=True)
        sys.exit(0)

    signal.signal(signal.SIGTERM, stop)
    signal.signal(signal.SIGINT, stop)
    try:
        wait_for_http(f"{base}/health")
    except RuntimeError as exc:
        print(exc, flush=True)
        stop()
    if demo:
        payload = {
            "name": "Demo run",
            "scenario": "merging",
            "total_episodes": demo_episodes,
            "stage_episodes": stage_episodes,
            "reward_interval": reward_interval,
            "approval_mode": "manual",
        }
        run = create_demo_run(payload)
        print(f"Demo run created: {base}/runs/{run.id}", flush=True)
    print(f"LearningFlow Studio is running at {base}  (Ctrl-C stops it)", flush=True)
    while all(child.poll() is None for child in children):
        time.sleep(0.5)
    print("a child process exited; stopping", flush=True)
    stop()
