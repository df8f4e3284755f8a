"""`learningflow remote` against a real server and worker: tokens, roles, the review loop, reports, errors."""

from __future__ import annotations

import pytest
from learningflow.cli.local_processes import free_port
from learningflow.cli.main import app
from typer.testing import CliRunner

NAME = "remote [cli] run"  # brackets: shown as typed, never read as rich markup


@pytest.fixture(scope="module")
def tokens(sqlite_stack) -> dict[str, str]:
    """An admin and a viewer token, both created through POST /api/auth/tokens."""
    admin = sqlite_stack.http.post("/api/auth/tokens", json={"name": "cli-admin"}).raise_for_status().json()
    viewer = sqlite_stack.client(*sqlite_stack.add_user("cli-viewer", "viewer"))
    created = viewer.post("/api/auth/tokens", json={"name": "cli"}).raise_for_status().json()
    viewer.close()
    return {"admin": admin["token"], "viewer": created["token"]}


def _cli(stack, token: str | None, *args: str, url: str | None = None):
    """Run `learningflow remote ARGS` with the connection in the environment; the token never shows."""
    env = {"LEARNINGFLOW_URL": url or stack.base_url, "LEARNINGFLOW_TOKEN": token}
    result = CliRunner().invoke(app, ["remote", *args], env=env)
    assert token is None or token not in result.output
    return result


def test_review_loop_through_the_cli(sqlite_stack, tokens, tmp_path):
    stack, admin, viewer = sqlite_stack, tokens["admin"], tokens["viewer"]
    args = ["--name", NAME, "--total-episodes", "4", "--stage-episodes", "4", "--approval-mode", "manual"]
    started = _cli(stack, admin, "start", *args, "--reward-interval", "8", "--eps-start", "0.5")
    assert started.exit_code == 0, started.output
    run_id = int(started.stdout.strip())
    created = stack.run(run_id)
    assert created["name"] == NAME and created["reward_interval"] == 8
    assert created["eps_schedule"] == {"start": 0.5, "decay": 0.8, "floor": 0.05}  # the rest: server defaults

    stack.wait_state(run_id, "awaiting_review", timeout=60)
    proposal = stack.run(run_id)["latest_proposal"]["id"]
    listing = _cli(stack, viewer, "runs")
    assert listing.exit_code == 0 and NAME in listing.output and "awaiting_review" in listing.output
    assert "0/4" in listing.output
    shown = _cli(stack, viewer, "show", str(run_id))
    assert shown.exit_code == 0 and f"latest proposal {proposal}: pending" in shown.output
    assert "no S/C/TO evaluation yet" in shown.output
    queued = _cli(stack, viewer, "pending")
    assert queued.exit_code == 0 and str(proposal) in queued.output and NAME in queued.output

    refused = _cli(stack, viewer, "approve", str(proposal))
    assert refused.exit_code == 1
    assert (
        "your role viewer may not approve proposals" in refused.output and "needs the reviewer role" in refused.output
    )
    assert stack.run(run_id)["state"] == "awaiting_review"

    no_comment = _cli(stack, admin, "reject", str(proposal))
    assert no_comment.exit_code == 2 and "--comment" in no_comment.output and "--next-cell" in no_comment.output

    paused = _cli(stack, admin, "control", str(run_id), "pause")
    assert paused.exit_code == 0 and "paused" in paused.output
    assert "no proposal awaits review" in _cli(stack, admin, "pending", "--run", str(run_id)).output
    assert _cli(stack, admin, "control", str(run_id), "resume").exit_code == 0
    assert stack.run(run_id)["state"] == "awaiting_review"

    approved = _cli(stack, admin, "approve", str(proposal))
    assert approved.exit_code == 0 and f"approved proposal {proposal}" in approved.output
    done = stack.wait_state(run_id, "done", timeout=60)
    assert done["episodes_done"] == 4 and done["latest_proposal"]["status"] == "approved"

    late = _cli(stack, admin, "control", str(run_id), "stop")
    assert late.exit_code == 1 and f"run {run_id} is done" in late.output

    target = tmp_path / "report.md"
    written = _cli(stack, viewer, "report", str(run_id), "--format", "md", "--output", str(target))
    assert written.exit_code == 0, written.output
    assert NAME in target.read_text()


def test_steering_through_the_cli(sqlite_stack, tokens):
    stack, admin = sqlite_stack, tokens["admin"]
    started = _cli(stack, admin, "start", "--total-episodes", "2", "--stage-episodes", "1", "--approval-mode", "manual")
    run_id = int(started.stdout.strip())
    first = stack.wait_for(lambda: (p := stack.run(run_id)["latest_proposal"]) and p["status"] == "pending" and p)
    rejected = _cli(stack, admin, "reject", str(first["id"]), "--next-cell", "low/normal", "--raise", "collision")
    assert rejected.exit_code == 0, rejected.output
    second = stack.wait_for(lambda: (p := stack.run(run_id)["latest_proposal"])["id"] != first["id"] and p)
    assert (
        second["curriculum_cell"] == "low/normal" and "Reviewer asked to raise collision" in second["reward_analysis"]
    )
    bad = _cli(stack, admin, "approve", str(second["id"]), "--cell", "moon/normal")
    assert bad.exit_code == 1 and "curriculum_cell: unknown curriculum cell 'moon/normal'" in bad.output
    approved = _cli(stack, admin, "approve", str(second["id"]), "--cell", "low/random", "--eps", "0")
    assert approved.exit_code == 0, approved.output
    (decision,) = [d for d in stack.run(run_id)["decisions"] if d["action"] != "reject"]
    assert (decision["final_cell"], decision["eps"]) == ("low/random", 0.0)
    unreadable = _cli(stack, admin, "approve", str(second["id"]), "--reward-file", "/nonexistent/reward.py")
    assert unreadable.exit_code == 1 and "--reward-file /nonexistent/reward.py: cannot read it" in unreadable.output


def test_whoami_and_server_validation_errors(sqlite_stack, tokens):
    me = _cli(sqlite_stack, tokens["viewer"], "whoami")
    assert me.exit_code == 0 and "cli-viewer (viewer) via token" in me.output
    bad = _cli(sqlite_stack, tokens["admin"], "start", "--total-episodes", "2", "--stage-episodes", "4")
    assert bad.exit_code == 1 and "stage_episodes must not exceed total_episodes" in bad.output
    missing = _cli(sqlite_stack, tokens["viewer"], "show", "999999")
    assert missing.exit_code == 1 and "run 999999 does not exist" in missing.output


def test_missing_revoked_and_misdirected_connections(sqlite_stack):
    nothing = _cli(sqlite_stack, None, "runs")
    assert nothing.exit_code == 1 and "no API token" in nothing.output and "POST /api/auth/tokens" in nothing.output

    created = sqlite_stack.http.post("/api/auth/tokens", json={"name": "to-revoke"}).raise_for_status().json()
    assert _cli(sqlite_stack, created["token"], "whoami").exit_code == 0
    sqlite_stack.http.delete(f"/api/auth/tokens/{created['id']}").raise_for_status()
    for command in (["whoami"], ["report", "1", "--format", "json", "--output", "/dev/null"]):
        revoked = _cli(sqlite_stack, created["token"], *command)
        assert revoked.exit_code == 1 and "token rejected (revoked or mistyped)" in revoked.output

    nowhere = f"http://127.0.0.1:{free_port()}"
    absent = _cli(sqlite_stack, created["token"], "runs", url=nowhere)
    assert absent.exit_code == 1 and f"no LearningFlow server answers at {nowhere}" in absent.output
