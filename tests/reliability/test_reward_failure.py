"""A reward program that raises during training: the stage fails cleanly, the run awaits review with the
traceback, the same code is up for review again, and fixing it trains the stage from scratch.

The approval check (`reward.check_edit`) would refuse these programs as edits, so they are planted as the
agents' proposal: code whose failure the dry run's states do not reach gets this far."""

from __future__ import annotations

from sqlmodel import select

from tests.support.dispatch import RecordingDispatcher


def propose(proposal_id: int, code: str) -> int:
    """Make `code` the proposal's own reward program (as if the agents had written it)."""
    from learningflow.store.db import session_scope
    from learningflow.store.models import Proposal

    with session_scope() as session:
        proposal = session.get(Proposal, proposal_id)
        proposal.reward_code = code
        session.add(proposal)
    return proposal_id


RAISES_LATE = """def reward(state):
    if state.step > 3:
        return 1.0 / 0.0, {}
    return 0.0, {"zero": 0.0}
"""


def test_reward_raising_in_training_returns_the_run_to_review(data_dir):
    from learningflow import runs
    from learningflow.schemas import Approve, RunCreate
    from learningflow.store.db import session_scope
    from learningflow.store.models import Episode, Proposal, Stage

    queue = RecordingDispatcher()
    run = runs.create_run(RunCreate(name="bad reward", total_episodes=8, stage_episodes=4), queue)
    first = runs.plan(run.id, queue)
    runs.approve(propose(first.id, RAISES_LATE), "tester", queue)

    runs.run_stage(run.id, 0, queue)  # returns normally: the worker's task ends cleanly

    with session_scope() as session:
        state = runs.get_run(session, run.id)
        assert state.state == "awaiting_review"
        assert "ZeroDivisionError" in state.error and "Traceback" in state.error
        proposals = session.exec(select(Proposal).where(Proposal.run_id == run.id).order_by(Proposal.id)).all()
        assert [p.status for p in proposals] == ["failed", "pending"]
        again = proposals[-1]
        assert again.reward_code == RAISES_LATE and "ZeroDivisionError" in again.error
        assert session.exec(select(Stage).where(Stage.run_id == run.id)).all() == []
        assert session.exec(select(Episode).where(Episode.run_id == run.id)).all() == []
        assert state.episodes_done == 0 and state.stages_done == 0

    fixed = RAISES_LATE.replace("return 1.0 / 0.0, {}", 'return 1.0, {"late": 1.0}')
    runs.approve(again.id, "tester", queue, Approve(reward_code=fixed))
    runs.run_stage(run.id, 0, queue)
    with session_scope() as session:
        state = runs.get_run(session, run.id)
        assert state.stages_done == 1 and state.error == ""
        indices = session.exec(select(Episode.index).where(Episode.run_id == run.id).order_by(Episode.index)).all()
        assert list(indices) == [0, 1, 2, 3]
    assert queue.sent[-1] == ("plan", run.id)


HANGS_LATE = """def reward(state):
    total = 0.0
    if state.step > 3:
        for i in range(1000):
            for j in range(1000):
                total += 1.0
    return total, {"busy": total}
"""


def test_reward_that_would_hang_is_stopped_by_its_work_budget_and_returns_to_review(data_dir):
    """`while` is refused statically; a long nested loop hits the per-call work budget, not the stage's clock."""
    from learningflow import runs
    from learningflow.schemas import RunCreate
    from learningflow.store.db import session_scope
    from learningflow.store.models import Episode

    queue = RecordingDispatcher()
    run = runs.create_run(RunCreate(name="slow reward", total_episodes=4, stage_episodes=4), queue)
    runs.approve(propose(runs.plan(run.id, queue).id, HANGS_LATE), "tester", queue)
    runs.run_stage(run.id, 0, queue)  # returns: the worker survives and takes the next task
    with session_scope() as session:
        state = runs.get_run(session, run.id)
        assert state.state == "awaiting_review"
        assert "more than 10000 loop iterations" in state.error and "line 5" in state.error
        assert session.exec(select(Episode).where(Episode.run_id == run.id)).all() == []


def test_a_duplicate_train_message_does_nothing_while_the_stage_is_held(data_dir):
    from learningflow import leases, runs
    from learningflow.schemas import RunCreate
    from learningflow.store.db import session_scope
    from learningflow.store.models import Stage

    queue = RecordingDispatcher()
    run = runs.create_run(RunCreate(name="dup", total_episodes=4, stage_episodes=4), queue)
    stage = runs.approve(runs.plan(run.id, queue).id, "tester", queue)
    with session_scope() as session:
        assert leases.claim_stage(session, stage.id)  # a live worker holds it (fresh heartbeat)
    runs.run_stage(run.id, 0, queue)  # the duplicate: returns at once
    with session_scope() as session:
        held = session.get(Stage, stage.id)
        assert (held.state, held.attempts) == ("running", 1)
        assert not leases.claim_stage(session, stage.id)
    assert leases.recover_stalled(queue) == []  # not stale yet: nothing requeued


def test_a_long_planning_round_is_not_taken_for_a_lost_one(data_dir, monkeypatch):
    import time

    from learningflow import leases, runs
    from learningflow.schemas import RunCreate

    # a lease of 1 s: a loaded machine (the suite's processes on two cores) may stall a thread for a few tenths
    monkeypatch.setenv("LEARNINGFLOW_PLAN_LEASE_S", "1.0")
    queue = RecordingDispatcher()
    run = runs.create_run(RunCreate(name="slow planner", total_episodes=4, stage_episodes=4), queue)
    time.sleep(1.5)  # queued longer than the lease before a worker takes the round: that must not count
    with leases.Heartbeat.planning(run.id):
        assert leases.recover_stalled(queue) == []  # a round (say a slow LLM) outlasting the lease twice over
        time.sleep(2.5)
        assert leases.recover_stalled(queue) == []
    time.sleep(1.5)  # the round's worker went silent: now the sweep queues the round again
    assert leases.recover_stalled(queue) == [("plan", run.id, -1)]
