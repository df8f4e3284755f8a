"""PostgreSQL connections cut: requests get a clear 503 (nothing half-written), and service comes back."""

from __future__ import annotations

import time
import uuid

import pytest
from learningflow.cli.local_processes import answers

from tests.reliability.processes import CutOff
from tests.support.stack import running_stack

pytestmark = pytest.mark.postgres


@pytest.fixture
def cut_postgres_stack(tmp_path):
    yield from _cut_stack(tmp_path, worker=False)


@pytest.fixture
def cut_postgres_worker_stack(tmp_path):
    yield from _cut_stack(tmp_path, worker=True)


def _cut_stack(tmp_path, worker: bool):
    """Web server (and worker) reaching PostgreSQL through a forwarder the test can cut."""
    if not answers("127.0.0.1", 5432):
        pytest.skip("PostgreSQL does not answer on 127.0.0.1:5432")
    import sqlalchemy as sa

    schema = f"lf_cut_{uuid.uuid4().hex[:8]}"
    admin = sa.create_engine("postgresql+psycopg://postgres@127.0.0.1:5432/test")
    with admin.begin() as conn:
        conn.execute(sa.text(f"CREATE SCHEMA {schema}"))
    proxy = CutOff(5432)
    url = f"postgresql+psycopg://postgres@127.0.0.1:{proxy.port}/test?options=-csearch_path%3D{schema}"
    try:
        # A short stage lease: the failed attempt cannot release its stage while the database is away, so the
        # recovery sweep hands it on once the lease runs out (60 s by default).
        env = {"DATABASE_URL": url, "LEARNINGFLOW_STAGE_LEASE_S": "3"}
        with running_stack(tmp_path / "stack", env, worker=worker) as stack:
            yield stack, proxy
    finally:
        proxy.close()
        with admin.begin() as conn:
            conn.execute(sa.text(f"DROP SCHEMA {schema} CASCADE"))
        admin.dispose()


def test_database_cut_gives_503_then_recovers(cut_postgres_stack):
    stack, proxy = cut_postgres_stack
    before = stack.http.get("/api/runs").json()
    proxy.cut()
    for method, path, body in (("GET", "/api/runs", None), ("POST", "/api/runs", {"total_episodes": 2})):
        response = stack.http.request(method, path, json=body)
        assert response.status_code == 503, response.text
        assert "database is unavailable" in response.json()["detail"]
        assert response.headers["retry-after"] == "5"
    proxy.restore()
    assert stack.wait_for(lambda: stack.http.get("/api/runs").status_code == 200, timeout=30, what="recovery")
    assert stack.http.get("/api/runs").json() == before  # the refused create left nothing behind


def test_worker_retries_the_stage_when_the_database_comes_back(cut_postgres_worker_stack):
    """Cut mid-stage: the episode write fails, the task retries with backoff, the stage reruns from its
    checkpoint, and the stored episodes have no duplicates and no holes."""
    stack, proxy = cut_postgres_worker_stack
    run = stack.http.post(
        "/api/runs", json={"name": "db cut", "total_episodes": 20, "stage_episodes": 20, "approval_mode": "auto"}
    ).json()
    stack.wait_for(
        lambda: stack.http.get(f"/api/runs/{run['id']}/episodes").json(), timeout=180, what="the first episodes"
    )
    proxy.cut()
    time.sleep(4)  # long enough for the worker's next batch write to fail (batches flush every second)
    proxy.restore()
    done = stack.wait_for(
        lambda: (r := stack.http.get(f"/api/runs/{run['id']}")).status_code == 200 and r.json()["state"] == "done",
        timeout=300,
        what="the run to finish after the outage",
    )
    assert done
    indices = [e["index"] for e in stack.http.get(f"/api/runs/{run['id']}/episodes").json()]
    assert indices == list(range(20))
    worker_log = (stack.logs / "worker.log").read_text()
    assert "OperationalError" in worker_log and "retry" in worker_log.lower()
