"""Method presets: who plans which stage, and whole runs of each preset through the workflow (tiny budgets)."""

from __future__ import annotations

import pytest
from learningflow.rl.presets import PRESETS, get_preset, stage_kwargs
from sqlmodel import select


def test_plans_and_fresh_policies_per_preset():
    assert [get_preset("vanilla").plans_at(i, 4) for i in range(4)] == [False] * 4
    assert [get_preset("learningflow").plans_at(i, 4) for i in range(4)] == [True] * 4
    assert not get_preset("learningflow_no_analysis").with_analysis
    ar0, ar5 = get_preset("autoreward_iter0"), get_preset("autoreward_iter5")
    assert [ar0.plans_at(i, 3) for i in range(3)] == [True, False, False]
    assert [ar5.plans_at(i, 12) for i in range(12)] == [i % 2 == 0 for i in range(12)]
    assert [ar5.fresh_policy_at(i, 12) for i in range(12)] == [i > 0 and i % 2 == 0 for i in range(12)]
    assert not any(get_preset("learningflow").fresh_policy_at(i, 5) for i in range(5))


def test_stage_kwargs():
    lf = stage_kwargs("learningflow", "dqn", 1, 4, "ck")
    assert lf["eps"] == pytest.approx(0.24) and lf["pool"] == () and lf["checkpoint_in"] == "ck"
    assert lf["algo"].algorithm == "dqn"
    van = stage_kwargs("vanilla", "ppo", 1, 4, "ck")
    assert van["eps"] == 1.0 and van["pool"] == ("empty/random", "low/random", "medium/random", "high/random")
    assert stage_kwargs("autoreward_iter5", "ppo", 2, 12, "ck")["checkpoint_in"] is None


def test_bad_method_and_budget_are_clear_errors():
    from learningflow.schemas import RunCreate
    from pydantic import ValidationError

    with pytest.raises(ValidationError, match="valid methods: vanilla, learningflow"):
        RunCreate(method="eureka")
    with pytest.raises(ValidationError, match="autoreward_iter5 needs at least 6 stages"):
        RunCreate(method="autoreward_iter5", total_episodes=4, stage_episodes=1)
    with pytest.raises(ValidationError, match="algorithm"):
        RunCreate(algorithm="trpo")


class Inline:
    """Runs the follow-up work at once in this process (the workflow's Dispatcher protocol)."""

    def plan(self, run_id: int) -> None:
        from learningflow import workflow

        workflow.plan(run_id, self)

    def train(self, run_id: int, stage_index: int) -> None:
        from learningflow import workflow

        workflow.run_stage(run_id, stage_index, self)


@pytest.mark.parametrize(
    ("method", "algorithm", "episodes"),
    [
        ("vanilla", "ppo", 2),
        ("autoreward_iter0", "dqn", 2),
        ("learningflow_no_analysis", "a2c", 1),
    ],
)
def test_preset_run_end_to_end(data_dir, monkeypatch, method, algorithm, episodes):
    monkeypatch.setenv("LEARNINGFLOW_N_ENVS", "1")
    from learningflow import workflow
    from learningflow.schemas import RunCreate
    from learningflow.sim.scenarios import default_reward_code
    from learningflow.store.db import session_scope
    from learningflow.store.models import AgentCall, Checkpoint, Decision, Episode, Run

    data = RunCreate(
        scenario="overtaking",
        method=method,
        algorithm=algorithm,
        total_episodes=episodes,
        stage_episodes=1,
        approval_mode="auto",
    )
    run_id = workflow.create_run(data, Inline()).id
    with session_scope() as s:
        run = s.get(Run, run_id)
        assert (run.state, run.method, run.algorithm, run.episodes_done) == ("done", method, algorithm, episodes)
        episodes_rows = s.exec(select(Episode).where(Episode.run_id == run_id)).all()
        assert len(episodes_rows) == episodes
        calls = s.exec(select(AgentCall).where(AgentCall.run_id == run_id)).all()
        decisions = s.exec(select(Decision).where(Decision.run_id == run_id)).all()
        assert len(decisions) == episodes and len(s.exec(select(Checkpoint)).all()) == episodes
        if method == "vanilla":  # no agents; the manual reward on the target mix
            assert calls == [] and all(d.final_code == default_reward_code("overtaking") for d in decisions)
            assert {e.cell.split("/")[1] for e in episodes_rows} == {"random"} and all(
                e.eps_pick for e in episodes_rows
            )
        elif method == "learningflow_no_analysis":
            assert calls and not {c.role for c in calls} & {"curriculum_analysis", "reward_analysis"}
        else:  # AutoReward: the agents plan only the first stage of the (single) training
            assert {c.proposal_id for c in calls} == {decisions[0].proposal_id}
            assert decisions[1].final_code == decisions[0].final_code


def test_every_preset_is_listed():
    assert set(PRESETS) == {
        "vanilla",
        "learningflow",
        "learningflow_no_analysis",
        "autoreward_iter0",
        "autoreward_iter5",
    }


def test_corrupt_checkpoint_fails_the_stage_clearly_and_keeps_earlier_work(data_dir, monkeypatch):
    from learningflow import workflow
    from learningflow.cli.train import LocalDispatcher
    from learningflow.rl.checkpoint import CheckpointError
    from learningflow.schemas import RunCreate
    from learningflow.store.db import session_scope
    from learningflow.store.models import Checkpoint, Episode, Run

    monkeypatch.setenv("LEARNINGFLOW_N_ENVS", "1")
    dispatcher = LocalDispatcher()
    data = RunCreate(scenario="overtaking", method="vanilla", total_episodes=2, stage_episodes=1, approval_mode="auto")
    run_id = workflow.create_run(data, dispatcher).id
    while dispatcher.tasks[0] != ("train", run_id, 1):  # run everything up to stage 1's training
        kind, *args = dispatcher.tasks.popleft()
        (workflow.plan if kind == "plan" else workflow.run_stage)(*args, dispatcher)
    with session_scope() as s:
        ckpt = s.exec(select(Checkpoint).where(Checkpoint.run_id == run_id)).one()
        path, sha = ckpt.path, ckpt.sha256
    with open(path, "r+b") as fh:  # damage the stage-0 checkpoint on disk
        fh.truncate(100)
    with pytest.raises(CheckpointError):
        dispatcher.drain()
    with session_scope() as s:
        run = s.get(Run, run_id)
        assert run.state == "failed" and "stage 1 failed: CheckpointError" in run.error and path in run.error
        assert len(s.exec(select(Episode).where(Episode.run_id == run_id)).all()) == 1  # stage 0 kept
        assert s.exec(select(Checkpoint).where(Checkpoint.run_id == run_id)).one().sha256 == sha
