"""Start the real thing for integration tests: migrations, a Celery worker and uvicorn, as processes."""

from __future__ import annotations

import os
import secrets
import subprocess
import sys
import time
from contextlib import contextmanager
from pathlib import Path

import httpx
from learningflow.cli.local_processes import free_port, stop_processes

REPO = Path(__file__).resolve().parents[2]


ADMIN = "admin"

# Migrates the stack's database, creates the first admin and an API token; prints the token. One light
# process (the CLI entry point imports every command and costs ~4 s more).
_BOOTSTRAP = """
from learningflow.cli.embedded import migrate
migrate()
from learningflow.auth.bootstrap import ensure_first_admin
from learningflow.auth.service import create_token
from learningflow.store.db import session_scope
from learningflow.store.models import User
from sqlmodel import select
ensure_first_admin(lambda _msg: None)
with session_scope() as session:
    user = session.exec(select(User).where(User.username == "admin")).one()
    print(create_token(session, user, "tests")[1])
"""


class Stack:
    """A running web server + worker pair sharing one database and broker.

    `http` is signed in as the admin (API token); `login(page)` signs a Playwright page in;
    `client(username, password)` is a browser-like client with session cookies and CSRF header.
    """

    def __init__(self, base_url: str, env: dict[str, str], logs: Path, token: str):
        self.base_url = base_url
        self.env = env
        self.logs = logs
        self.admin = (ADMIN, env["LEARNINGFLOW_ADMIN_PASSWORD"])
        self.token = token
        self.auth_headers = {"Authorization": f"Bearer {token}"}
        self.http = httpx.Client(base_url=base_url, timeout=30, headers=self.auth_headers)
        self.anonymous = httpx.Client(base_url=base_url, timeout=30)

    def client(self, username: str, password: str) -> httpx.Client:
        """Log in through the login form like a browser; the client sends the CSRF header on every request."""
        client = httpx.Client(base_url=self.base_url, timeout=30)
        response = client.post("/login", data={"username": username, "password": password})
        assert response.status_code == 303, f"login as {username} failed: {response.status_code} {response.text[:200]}"
        client.headers["X-CSRF-Token"] = client.cookies["lf_csrf"]
        return client

    def add_user(self, username: str, role: str, password: str | None = None) -> tuple[str, str]:
        """Create an account through the admin API (idempotent per username); returns its credentials."""
        password = password or secrets.token_urlsafe(12)
        response = self.http.post("/api/users", json={"username": username, "password": password, "role": role})
        if response.status_code == 409:  # exists: reset its password and role
            user = next(u for u in self.http.get("/api/users").json() if u["username"] == username)
            body = {"password": password, "role": role, "must_change_password": False}
            self.http.patch(f"/api/users/{user['id']}", json=body).raise_for_status()
        else:
            response.raise_for_status()
        return username, password

    def login(self, page, username: str | None = None, password: str | None = None) -> None:
        """Sign a Playwright page in through the login form (as the admin by default)."""
        username, password = (username, password) if username else self.admin
        page.goto(self.base_url + "/login")
        page.fill("input[name=username]", username)
        page.fill("input[name=password]", password)
        page.click("#login-form button[type=submit]")
        page.wait_for_url(lambda url: "/login" not in url)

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
    env.setdefault("LEARNINGFLOW_ADMIN_PASSWORD", secrets.token_urlsafe(12))
    return env


@contextmanager
def running_stack(data_dir: Path, extra_env: dict[str, str] | None = None, worker: bool = True):
    """Migrate, start worker and server on a free port, yield a Stack, stop both."""
    data_dir.mkdir(parents=True, exist_ok=True)
    env = _env(data_dir, extra_env or {})
    py = sys.executable
    boot = subprocess.run([py, "-c", _BOOTSTRAP], env=env, check=True, cwd=REPO, capture_output=True, text=True)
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
    stack = Stack(f"http://127.0.0.1:{port}", env, logs, boot.stdout.strip().splitlines()[-1])
    try:
        stack.wait_for(lambda: _healthy(stack), timeout=60, interval=0.2, what="server health")
        yield stack
    finally:
        stack.http.close()
        stack.anonymous.close()
        # Test data is thrown away: a worker mid-stage or a server holding an endless event stream open
        # need not be waited for as long as a real deployment would.
        stop_processes(procs, timeout_s=3)


LIVING = {"planning", "awaiting_review", "training", "evaluating", "paused"}


def stop_living_runs(stack: Stack) -> None:
    """Stop every run of the stack that has not ended (a stage in training ends at its boundary)."""
    for run in stack.http.get("/api/runs").json():
        if run["state"] in LIVING:
            stack.http.post(f"/api/runs/{run['id']}/control", json={"action": "stop"})  # 409: ended meanwhile


def _healthy(stack: Stack) -> bool:
    try:
        return stack.http.get("/health").status_code == 200
    except httpx.HTTPError:
        return False
