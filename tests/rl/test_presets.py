"""Method presets: who plans which stage, and whole runs of each preset through the run state machine (tiny budgets)."""

from __future__ import annotations

import pytest
from learningflow.rl.presets import PRESETS
from sqlmodel import select


def test_eps_schedule_is_checked_with_clear_errors():
    from learningflow.schemas import RunCreate
    from pydantic import ValidationError

    assert RunCreate(eps_schedule={"start": 0.6}).eps_schedule.at(1) == pytest.approx(0.48)
    with pytest.raises(ValidationError, match="floor .* must not exceed eps start"):
        RunCreate(eps_schedule={"start": 0.1, "floor": 0.2})
    with pytest.raises(ValidationError, match="eps_schedule.speed"):
        RunCreate(eps_schedule={"speed": 2})
    with pytest.raises(ValidationError, match="reward_interval"):
        RunCreate(reward_interval=0)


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

    def plan(self, run_id: int, delay_s: float = 0.0) -> None:
        from learningflow import runs

        runs.plan(run_id, self)

    def train(self, run_id: int, stage_index: int) -> None:
        from learningflow import runs

        runs.run_stage(run_id, stage_index, self)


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
    from learningflow import runs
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
    run_id = runs.create_run(data, Inline()).id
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


def test_curriculum_replans_every_stage_and_reward_every_interval(data_dir, monkeypatch):
    """N_C = 1 episode, N_R = 2: stages 0 and 2 write a reward, 1 and 3 keep it; eps follows the run's schedule."""
    monkeypatch.setenv("LEARNINGFLOW_N_ENVS", "1")
    from learningflow import runs
    from learningflow.reports.export import report_data
    from learningflow.reports.series import run_series
    from learningflow.reports.views import proposal_view
    from learningflow.schemas import RunCreate
    from learningflow.store.db import session_scope
    from learningflow.store.models import AgentCall, Proposal, RunEvent

    data = RunCreate(
        scenario="overtaking",
        total_episodes=4,
        stage_episodes=1,
        reward_interval=2,
        eps_schedule={"start": 0.5, "decay": 0.5, "floor": 0.1},
        approval_mode="auto",
    )
    run_id = runs.create_run(data, Inline()).id
    with session_scope() as s:
        run = runs.get_run(s, run_id)
        assert run.state == "done" and run.reward_interval == 2
        props = s.exec(select(Proposal).where(Proposal.run_id == run_id).order_by(Proposal.stage_index)).all()
        roles = {
            p.stage_index: {c.role for c in s.exec(select(AgentCall).where(AgentCall.proposal_id == p.id)).all()}
            for p in props
        }
        assert "reward_generation" in roles[0] and "reward_generation" in roles[2]
        assert "curriculum_generation" in roles[1] and not roles[1] & {"reward_generation", "reward_analysis"}
        assert not roles[3] & {"reward_generation", "reward_analysis"}
        for p in props:
            view = proposal_view(p, run)
            assert view["reward_revised"] == (p.stage_index % 2 == 0)
            if p.stage_index in (1, 3):
                assert p.reward_code == p.base_reward_code and view["diff"] == ""
        # Reward versions are distinct programs, not stages: the curriculum-only rounds add none.
        versions = [v.stage_index for v in runs.build_memory(s, run).reward_versions]
        assert versions[0] == 0 and set(versions) <= {0, 2}
        assert [v["stage_index"] for v in report_data(s, run_id)["reward_versions"]] == versions
        assert proposal_view(props[1], run)["next_reward_stage"] == 2
        assert proposal_view(props[3], run)["next_reward_stage"] is None
        streamed = [
            e.payload["eps"]
            for e in s.exec(select(RunEvent).where(RunEvent.run_id == run_id)).all()
            if e.kind == "episodes"
        ]
        assert streamed == pytest.approx([0.5, 0.25, 0.125, 0.1])
        assert run_series(s, run_id)["eps"] == pytest.approx([0.5, 0.25, 0.125, 0.1])


def test_every_preset_is_listed():
    assert set(PRESETS) == {
        "vanilla",
        "learningflow",
        "learningflow_no_analysis",
        "autoreward_iter0",
        "autoreward_iter5",
    }


def test_corrupt_checkpoint_fails_the_stage_clearly_and_keeps_earlier_work(data_dir, monkeypatch):
    from learningflow import runs
    from learningflow.cli.train import LocalDispatcher
    from learningflow.rl.checkpoint import CheckpointError
    from learningflow.schemas import RunCreate
    from learningflow.store.db import session_scope
    from learningflow.store.models import Checkpoint, Episode, Run

    monkeypatch.setenv("LEARNINGFLOW_N_ENVS", "1")
    dispatcher = LocalDispatcher()
    data = RunCreate(scenario="overtaking", method="vanilla", total_episodes=2, stage_episodes=1, approval_mode="auto")
    run_id = runs.create_run(data, dispatcher).id
    while dispatcher.tasks[0] != ("train", run_id, 1):  # run everything up to stage 1's training
        kind, *args = dispatcher.tasks.popleft()
        (runs.plan if kind == "plan" else runs.run_stage)(*args, dispatcher)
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
