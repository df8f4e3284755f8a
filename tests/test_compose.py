"""The compose file must stay valid: `docker-compose config -q` (no Docker engine needed)."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest
import yaml

REPO = Path(__file__).resolve().parents[1]


def test_compose_file_is_valid():
    exe = shutil.which("docker-compose")
    if exe is None:
        pytest.fail("docker-compose is missing: run `make test` (it installs Debian's docker-compose)")
    env = {**os.environ, "LEARNINGFLOW_SECRET_KEY": "k" * 40, "LEARNINGFLOW_ADMIN_PASSWORD": "a-long-password"}
    result = subprocess.run([exe, "config", "-q"], cwd=REPO, capture_output=True, text=True, env=env)
    assert result.returncode == 0, result.stderr


@pytest.mark.parametrize("missing", ["LEARNINGFLOW_SECRET_KEY", "LEARNINGFLOW_ADMIN_PASSWORD"])
def test_compose_refuses_to_start_without_secret_key_or_admin_password(missing):
    exe = shutil.which("docker-compose")
    if exe is None:
        pytest.fail("docker-compose is missing: run `make test` (it installs Debian's docker-compose)")
    env = {**os.environ, "LEARNINGFLOW_SECRET_KEY": "k" * 40, "LEARNINGFLOW_ADMIN_PASSWORD": "a-long-password"}
    del env[missing]
    result = subprocess.run([exe, "config", "-q"], cwd=REPO, capture_output=True, text=True, env=env)
    assert result.returncode != 0 and missing in result.stderr


def test_compose_runs_migrations_before_web_and_worker():
    services = yaml.safe_load((REPO / "docker-compose.yml").read_text())["services"]
    assert {"web", "worker", "redis", "postgres", "migrate"} <= set(services)
    for name in ("web", "worker"):
        assert services[name]["depends_on"]["migrate"]["condition"] == "service_completed_successfully"
    assert services["migrate"]["command"] == ["learningflow", "migrate"]
