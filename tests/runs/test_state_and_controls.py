"""The run state machine in-process on a fresh SQLite database: controls, the stage-boundary rule and the
one check of an edited reward at approval. Rows are set up directly; nothing of ours is replaced."""

from __future__ import annotations

import pytest
from learningflow import runs
from learningflow.runs.state import at_boundary
from learningflow.schemas import Approve, RunCreate
from learningflow.sim.scenarios import default_reward_code
from learningflow.store.db import session_scope
from learningflow.store.models import (
    ApprovalMode,
    Decision,
    Episode,
    Proposal,
    ProposalStatus,
    Run,
    RunControl,
    RunEvent,
    RunState,
    Stage,
)
from sqlmodel import select

from tests.support.dispatch import RecordingDispatcher


def _run_waiting(queue, approval_mode="manual") -> tuple[int, int]:
    """A run awaiting review of a pending proposal for stage 0 (as a planning round leaves it)."""
    run = runs.create_run(RunCreate(total_episodes=4, stage_episodes=2, approval_mode=approval_mode), queue)
    with session_scope() as session:
        row = session.get(Run, run.id)
        proposal = Proposal(
            run_id=run.id,
            stage_index=0,
            team_label="rule-based (no LLM)",
            curriculum_cell="empty/normal",
            curriculum_analysis="",
            curriculum_rationale="start easy",
            reward_analysis="",
            reward_code=row.active_reward_code + "\n# revised\n",
            base_reward_code=row.active_reward_code,
        )
        session.add(proposal)
        runs.set_state(session, row, RunState.awaiting_review)
        session.flush()
        return run.id, proposal.id


def _state(run_id: int) -> tuple[str, str]:
    with session_scope() as session:
        run = session.get(Run, run_id)
        return run.state, run.control


def test_pause_and_resume_act_at_once_while_the_run_waits(data_dir):
    queue = RecordingDispatcher()
    run_id, proposal_id = _run_waiting(queue)
    runs.control_run(run_id, "pause", "dana", queue)
    assert _state(run_id) == (RunState.paused, RunControl.none)
    with pytest.raises(runs.Conflict, match="already paused"):
        runs.control_run(run_id, "pause", "dana", queue)
    with pytest.raises(runs.Conflict, match="resume it before deciding"):
        runs.approve(proposal_id, "dana", queue)
    runs.control_run(run_id, "resume", "dana", queue)
    assert _state(run_id) == (RunState.awaiting_review, RunControl.none)  # the pending proposal waits again
    assert queue.sent == [("plan", run_id)]  # only create_run's round: resuming did not re-plan
    with session_scope() as session:
        audit = [e.payload for e in session.exec(select(RunEvent).where(RunEvent.kind == "control")).all()]
    assert [(a["action"], a["actor"]) for a in audit] == [("pause", "dana"), ("resume", "dana")]


def test_resume_approves_a_pending_proposal_the_policy_automates(data_dir):
    queue = RecordingDispatcher()
    run_id, proposal_id = _run_waiting(queue)
    runs.control_run(run_id, "pause", "dana", queue)
    with session_scope() as session:
        run = session.get(Run, run_id)
        run.approval_mode = ApprovalMode.auto
        session.add(run)
    runs.control_run(run_id, "resume", "dana", queue)
    assert _state(run_id)[0] == RunState.training and queue.sent[-1] == ("train", run_id, 0)
    with session_scope() as session:
        assert session.get(Proposal, proposal_id).status == ProposalStatus.approved


def test_stop_while_waiting_ends_the_run_and_stales_its_proposal(data_dir):
    queue = RecordingDispatcher()
    run_id, proposal_id = _run_waiting(queue)
    runs.control_run(run_id, "stop", "dana", queue)
    assert _state(run_id) == (RunState.stopped, RunControl.none)
    with session_scope() as session:
        assert session.get(Proposal, proposal_id).status == ProposalStatus.stale
    with pytest.raises(runs.Conflict, match="is stopped; it cannot be paused"):
        runs.control_run(run_id, "resume", "dana", queue)


def test_an_unknown_control_is_refused_by_name(data_dir):
    queue = RecordingDispatcher()
    run_id, _ = _run_waiting(queue)
    with pytest.raises(runs.WorkflowError, match="unknown action 'restart'; use pause, resume or stop"):
        runs.control_run(run_id, "restart", "dana", queue)


@pytest.mark.parametrize(
    ("control", "state", "moved_on"),
    [
        (RunControl.none, RunState.planning, True),
        (RunControl.pause, RunState.paused, False),
        (RunControl.stop, RunState.stopped, False),
    ],
)
def test_a_stage_boundary_honours_a_requested_pause_or_stop(data_dir, control, state, moved_on):
    queue = RecordingDispatcher()
    run_id, proposal_id = _run_waiting(queue)
    with session_scope() as session:
        run = session.get(Run, run_id)
        runs.set_state(session, run, RunState.training)
    if control != RunControl.none:  # asked for while a worker trains: acted on at the boundary, not now
        runs.control_run(run_id, control.value, "dana", queue)
        assert _state(run_id) == (RunState.training, control)
    with session_scope() as session:
        run = session.get(Run, run_id)
        assert at_boundary(session, run, RunState.planning) is moved_on
    assert _state(run_id) == (state, RunControl.none)
    with session_scope() as session:
        stale = session.get(Proposal, proposal_id).status == ProposalStatus.stale
    assert stale is (control == RunControl.stop)


def test_a_failing_edit_is_refused_on_its_line_and_loses_nothing(data_dir):
    queue = RecordingDispatcher()
    run_id, proposal_id = _run_waiting(queue)
    broken = "def reward(state):\n    total = 1.0\n    return total +\n"
    with pytest.raises(runs.RejectedEdit) as refused:
        runs.approve(proposal_id, "dana", queue, Approve(reward_code=broken))
    assert refused.value.status_code == 422
    payload = refused.value.payload()
    assert payload["detail"].startswith("edited reward code is rejected: ")
    assert [e["line"] for e in payload["errors"]] == [3]
    with session_scope() as session:
        assert session.get(Proposal, proposal_id).status == ProposalStatus.pending
        assert session.exec(select(Decision)).all() == []
    assert _state(run_id)[0] == RunState.awaiting_review


def test_an_edit_that_passes_is_what_trains(data_dir):
    queue = RecordingDispatcher()
    run_id, proposal_id = _run_waiting(queue)
    edited = default_reward_code("merging").replace("def reward(state):", "def reward(state):  # reviewer", 1)
    stage = runs.approve(proposal_id, "dana", queue, Approve(reward_code=edited, comment="tidier"))
    assert (stage.index, queue.sent[-1]) == (0, ("train", run_id, 0))
    with session_scope() as session:
        decision = session.exec(select(Decision)).one()
        assert (decision.action, decision.final_code, decision.actor) == ("edit_approve", edited, "dana")
        assert session.get(Run, run_id).active_reward_code == edited
        memory = runs.build_memory(session, session.get(Run, run_id))
    assert [(n.action, n.edited) for n in memory.feedback] == [("edit_approve", True)]


def test_a_stage_that_lost_its_worker_too_often_fails_the_run_with_the_reason(data_dir, monkeypatch):
    monkeypatch.setenv("LEARNINGFLOW_STAGE_MAX_ATTEMPTS", "2")
    queue = RecordingDispatcher()
    run_id, proposal_id = _run_waiting(queue)
    runs.approve(proposal_id, actor="tester", dispatcher=queue)  # stage 0 queued for a worker
    with session_scope() as session:
        stage = session.exec(select(Stage).where(Stage.run_id == run_id)).one()
        stage.attempts = 2  # two workers took it and died (SIGKILL: no chance to say so)
        session.add(stage)
    runs.run_stage(run_id, 0, queue)  # the third claim gives up instead of training
    with session_scope() as session:
        run, stage = session.get(Run, run_id), session.exec(select(Stage).where(Stage.run_id == run_id)).one()
        assert run.state == RunState.failed and stage.state == "failed" and stage.attempts == 3
        assert "its worker was lost 2 times" in run.error and "LEARNINGFLOW_STAGE_MAX_ATTEMPTS=2" in run.error
        assert session.exec(select(Episode).where(Episode.run_id == run_id)).first() is None  # nothing trained
