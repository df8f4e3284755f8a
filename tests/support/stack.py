"""Start the real thing for integration tests: migrations, a Celery worker and uvicorn, as processes."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
from contextlib import contextmanager
from pathlib import Path

import httpx

REPO = Path(__file__).resolve().parents[2]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def answers(host: str, port: int) -> bool:
    try:
        with socket.create_connection((host, port), timeout=1):
            return True
    except OSError:
        return False


class Stack:
    """A running web server + worker pair sharing one database and broker."""

    def __init__(self, base_url: str, env: dict[str, str], logs: Path):
        self.base_url = base_url
        self.env = env
        self.logs = logs
        self.http = httpx.Client(base_url=base_url, timeout=30)

    def wait_for(self, predicate, timeout: float = 180.0, interval: float = 0.5, what: str = "condition"):
        """Poll `predicate()` until it returns a truthy value."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            value = predicate()
            if value:
                return value
            time.sleep(interval)
        raise AssertionError(f"timed out after {timeout:.0f} s waiting for {what}; logs in {self.logs}")

    def run(self, run_id: int) -> dict:
        return self.http.get(f"/api/runs/{run_id}").raise_for_status().json()

    def wait_state(self, run_id: int, *states: str, timeout: float = 180.0) -> dict:
        return self.wait_for(
            lambda: (r := self.run(run_id))["state"] in states and r, timeout, what=f"run {run_id} in {states}"
        )


def _env(data_dir: Path, extra: dict[str, str]) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in {"DATABASE_URL", "REDIS_URL"}}
    env.update({"LEARNINGFLOW_DATA_DIR": str(data_dir), "PYTHONUNBUFFERED": "1", **extra})
    return env


@contextmanager
def running_stack(data_dir: Path, extra_env: dict[str, str] | None = None, worker: bool = True):
    """Migrate, start worker and server on a free port, yield a Stack, stop both."""
    data_dir.mkdir(parents=True, exist_ok=True)
    env = _env(data_dir, extra_env or {})
    py = sys.executable
    subprocess.run([py, "-m", "learningflow.cli.main", "migrate"], env=env, check=True, cwd=REPO, capture_output=True)
    port = free_port()
    procs = []
    logs = data_dir / "logs"
    logs.mkdir(exist_ok=True)
    from learningflow.cli.embedded import server_command, worker_command

    if worker:
        procs.append(
            subprocess.Popen(
                worker_command(1), env=env, cwd=REPO, stdout=open(logs / "worker.log", "w"), stderr=subprocess.STDOUT
            )
        )
    procs.append(
        subprocess.Popen(
            server_command("127.0.0.1", port),
            env=env,
            cwd=REPO,
            stdout=open(logs / "server.log", "w"),
            stderr=subprocess.STDOUT,
        )
    )
    stack = Stack(f"http://127.0.0.1:{port}", env, logs)
    try:
        stack.wait_for(lambda: _healthy(stack), timeout=60, interval=0.2, what="server health")
        yield stack
    finally:
        for p in procs:
            p.terminate()
        for p in procs:
            try:
                p.wait(timeout=15)
            except subprocess.TimeoutExpired:
                p.kill()
        stack.http.close()


def _healthy(stack: Stack) -> bool:
    try:
        return stack.http.get("/health").status_code == 200
    except httpx.HTTPError:
        return False
