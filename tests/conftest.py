"""Shared fixtures: an isolated embedded data dir, and the live stacks (SQLite, PostgreSQL + Redis)."""

from __future__ import annotations

import uuid

import pytest
from learningflow.cli.local_processes import answers

from tests.support.stack import running_stack, stop_living_runs


@pytest.fixture
def data_dir(tmp_path, monkeypatch):
    """Point the settings at a fresh data dir with a migrated SQLite database."""
    from learningflow.settings import get_settings
    from learningflow.store.db import engine_for

    monkeypatch.setenv("LEARNINGFLOW_DATA_DIR", str(tmp_path / "data"))
    monkeypatch.delenv("DATABASE_URL", raising=False)
    monkeypatch.delenv("REDIS_URL", raising=False)
    get_settings.cache_clear()
    engine_for.cache_clear()
    from learningflow.cli.embedded import migrate

    migrate()
    yield tmp_path / "data"
    get_settings.cache_clear()
    engine_for.cache_clear()


@pytest.fixture(scope="session")
def _embedded_stack(tmp_path_factory):
    with running_stack(tmp_path_factory.mktemp("embedded")) as stack:
        yield stack


@pytest.fixture(scope="module")
def sqlite_stack(_embedded_stack):
    """Embedded mode for real: SQLite + kombu filesystem broker, a Celery worker and uvicorn. One stack per
    test process (starting one costs ~10 s); each module's runs are stopped when it ends, so the next
    module's work does not queue behind them."""
    yield _embedded_stack
    stop_living_runs(_embedded_stack)


@pytest.fixture(scope="module")
def postgres_redis_stack(_deployed_stack):
    """Deployed mode: PostgreSQL and Redis (shared per test process like `sqlite_stack`)."""
    yield _deployed_stack
    stop_living_runs(_deployed_stack)


@pytest.fixture(scope="session")
def _deployed_stack(tmp_path_factory):
    """Deployed mode: PostgreSQL (own schema) and a Redis of its own (own port: other test runs on this
    machine cannot consume or flush its queue); skipped if PostgreSQL or redis-server is absent."""
    if not answers("127.0.0.1", 5432):
        pytest.skip("PostgreSQL does not answer on 127.0.0.1:5432")
    import shutil

    if shutil.which("redis-server") is None:
        pytest.skip("redis-server is not installed")
    import sqlalchemy as sa
    from learningflow.cli.local_processes import PrivateRedis

    schema = f"lf_test_{uuid.uuid4().hex[:8]}"
    admin = sa.create_engine("postgresql+psycopg://postgres@127.0.0.1:5432/test")
    with admin.begin() as conn:
        conn.execute(sa.text(f"CREATE SCHEMA {schema}"))
    url = f"postgresql+psycopg://postgres@127.0.0.1:5432/test?options=-csearch_path%3D{schema}"
    redis = PrivateRedis(tmp_path_factory.mktemp("redis"))
    redis.start()
    try:
        with running_stack(tmp_path_factory.mktemp("deployed"), {"DATABASE_URL": url, "REDIS_URL": redis.url}) as stack:
            yield stack
    finally:
        redis.kill()
        with admin.begin() as conn:
            conn.execute(sa.text(f"DROP SCHEMA {schema} CASCADE"))
        admin.dispose()
