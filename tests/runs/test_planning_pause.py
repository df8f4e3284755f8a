"""Planning in-process on a fresh database: bad LLM settings pause the run with a reason, resume re-plans."""

from __future__ import annotations

from learningflow import runs
from learningflow.schemas import RunCreate
from learningflow.store.db import session_scope
from learningflow.store.models import AgentCall, RunState
from sqlmodel import select

from tests.support.dispatch import RecordingDispatcher


def test_bad_llm_settings_pause_the_run_and_resume_plans_again(data_dir, monkeypatch):
    queue = RecordingDispatcher()
    monkeypatch.setenv("LEARNINGFLOW_LLM_BASE_URL", "ftp://models.example")
    run = runs.create_run(RunCreate(agent_team="openai", total_episodes=2, stage_episodes=1), queue)
    assert runs.plan(run.id, queue) is None
    with session_scope() as session:
        paused = runs.get_run(session, run.id)
        assert paused.state == RunState.paused
        assert (
            "agent team 'openai' cannot be set up" in paused.error and "base_url must start with http" in paused.error
        )
        assert session.exec(select(AgentCall)).all() == []

    monkeypatch.delenv("LEARNINGFLOW_LLM_BASE_URL")
    runs.control_run(run.id, "resume", "dana", queue)
    assert queue.sent[-1] == ("plan", run.id)
    with session_scope() as session:
        resumed = runs.get_run(session, run.id)
        assert (resumed.state, resumed.error) == (RunState.planning, "")
