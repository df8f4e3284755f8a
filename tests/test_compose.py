"""The compose file must stay valid: `docker-compose config -q` (no Docker engine needed)."""

from __future__ import annotations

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
    result = subprocess.run([exe, "config", "-q"], cwd=REPO, capture_output=True, text=True)
    assert result.returncode == 0, result.stderr


def test_compose_runs_migrations_before_web_and_worker():
    services = yaml.safe_load((REPO / "docker-compose.yml").read_text())["services"]
    assert {"web", "worker", "redis", "postgres", "migrate"} <= set(services)
    for name in ("web", "worker"):
        assert services[name]["depends_on"]["migrate"]["condition"] == "service_completed_successfully"
    assert services["migrate"]["command"] == ["learningflow", "migrate"]
