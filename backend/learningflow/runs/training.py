"""Training one approved stage: claim it, train from the last checkpoint, store episodes and checkpoint."""

from __future__ import annotations

import traceback
from dataclasses import asdict
from pathlib import Path
from types import SimpleNamespace

from sqlalchemy import insert
from sqlalchemy.exc import OperationalError
from sqlmodel import Session, delete, select

from learningflow import events, leases
from learningflow.reward import RewardCodeError, RewardRuntimeError
from learningflow.rl.curriculum import Rehearsal
from learningflow.rl.recording import EpisodeRecord
from learningflow.rl.schedule import RunSchedule
from learningflow.rl.trainer import StageSpec, train_stage
from learningflow.runs.dispatch import Dispatcher
from learningflow.runs.errors import get_run
from learningflow.runs.memory import approval_of
from learningflow.runs.state import at_boundary, set_state
from learningflow.settings import get_settings
from learningflow.store import rollup
from learningflow.store.db import session_scope
from learningflow.store.models import (
    Checkpoint,
    Episode,
    Proposal,
    ProposalStatus,
    Run,
    RunState,
    Stage,
    StageState,
    utcnow,
)


def checkpoint_path(run_id: int, stage_index: int) -> Path:
    return get_settings().checkpoints_dir / f"run{run_id}" / f"stage{stage_index}.zip"


def run_stage(run_id: int, stage_index: int, dispatcher: Dispatcher) -> None:
    """Train one approved stage; idempotent: a rerun replaces a half-written stage, a done one is skipped."""
    with session_scope() as session:
        run = get_run(session, run_id)
        stage = session.exec(select(Stage).where(Stage.run_id == run_id, Stage.index == stage_index)).first()
        if stage is None or run.state != RunState.training or not leases.claim_stage(session, stage.id):
            return  # done, held by a live worker, or the run moved on: a duplicate message does nothing
        session.refresh(stage)
        limit = leases.lease_settings().stage_max_attempts
        if stage.attempts > limit:  # a stage that kills its worker must not take every worker down in turn
            _give_up(session, run, stage, limit)
            spec = None
        else:
            spec = _start(session, run, stage)
    if spec is None:
        events.announce(run_id)
        return
    try:
        with leases.Heartbeat.stage(stage.id):
            result = train_stage(spec, episode_sink(run_id, stage_index, spec.eps))
    except (RewardRuntimeError, RewardCodeError) as exc:
        _reward_failed(run_id, stage.id, exc, spec.reward_code)
        return
    except OperationalError:  # the database went away: not the stage's fault; the task retries with backoff
        leases.release(stage.id)
        raise
    except Exception as exc:
        _stage_failed(run_id, stage.id, exc)
        raise
    with session_scope() as session:
        run, stage = get_run(session, run_id), session.get(Stage, stage.id)
        session.add(
            Checkpoint(
                run_id=run_id,
                stage_index=stage_index,
                path=str(result.checkpoint),
                sha256=result.sha256,
                episodes=run.episodes_done + result.episodes,
                timesteps=result.timesteps,
                environment=result.state.environment if result.state else None,
            )
        )
        stage.state, stage.episodes, stage.finished_at = StageState.done, result.episodes, utcnow()
        session.add(stage)
        run.episodes_done += result.episodes
        run.timesteps_done = result.timesteps
        run.stages_done += 1
        replan = False
        if run.episodes_done >= run.total_episodes:
            set_state(session, run, RunState.done)
        else:
            replan = at_boundary(session, run, RunState.planning)
    events.announce(run_id)
    if replan:
        dispatcher.plan(run_id)


def _start(session: Session, run: Run, stage: Stage) -> StageSpec:
    """Mark the claimed stage running (its partial episodes of an earlier attempt dropped) and say what it trains."""
    proposal = session.get(Proposal, stage.proposal_id)
    previous = session.exec(
        select(Checkpoint).where(Checkpoint.run_id == run.id, Checkpoint.stage_index == stage.index - 1)
    ).first()
    _drop_stage_episodes(session, run, stage.index)
    stage.state, stage.started_at = StageState.running, utcnow()
    session.add(stage)
    schedule = RunSchedule.of(run)
    approval = approval_of(session, proposal.id)
    fields = schedule.stage_fields(run.algorithm, stage.index, Path(previous.path) if previous else None)
    if approval.eps is not None:  # the reviewer set this stage's eps
        fields["eps"] = approval.eps
    overridden = approval.final_cell not in ("", proposal.curriculum_cell)
    if proposal.rehearsal and not overridden:  # the agents' rehearsal goes with their cell, not a reviewer's choice
        fields["rehearsal"] = Rehearsal.model_validate(proposal.rehearsal)
    return StageSpec(
        scenario=run.scenario,
        reward_code=approval.final_code,
        cell=approval.final_cell or proposal.curriculum_cell,  # the reviewer's choice of cell, if any
        episodes=min(run.stage_episodes, run.total_episodes - run.episodes_done),
        first_episode=run.episodes_done,
        seed=schedule.stage_seed(run.seed, stage.index),
        checkpoint_out=checkpoint_path(run.id, stage.index),
        n_envs=run.n_envs,
        **fields,
    )


def episode_sink(run_id: int, stage_index: int, eps: float):
    def write(batch: list[EpisodeRecord]) -> None:
        records = [asdict(r) for r in batch]
        rows = [{"run_id": run_id, "stage_index": stage_index, **r} for r in records]
        with session_scope() as session:
            session.execute(insert(Episode), rows)  # Core insert: no ORM objects on the hot path
            rollup.add(session, run_id, [SimpleNamespace(**r) for r in rows])  # chart sums, same transaction
            payload = {"episodes": records, "stage_index": stage_index, "eps": eps}
            events.record(session, run_id, "episodes", payload)
        events.announce(run_id)

    return write


def _drop_stage_episodes(session: Session, run: Run, stage_index: int) -> None:
    """Forget the episodes of an unfinished attempt at a stage (it reruns from the last checkpoint), with
    their chart sums; a `rewind` event tells live pages, which saw them streamed, to reload the curves."""
    dropped = session.exec(delete(Episode).where(Episode.run_id == run.id, Episode.stage_index == stage_index))
    rollup.rebuild_from(session, run.id, run.episodes_done)
    if dropped.rowcount:
        events.record(session, run.id, "rewind", {"stage_index": stage_index, "first_episode": run.episodes_done})


def _reward_failed(run_id: int, stage_id: int, exc: Exception, code: str) -> None:
    """The approved reward broke during training: drop the stage, and put its proposal back for review
    with the traceback (one transaction), so a person can fix the code or reject it; nothing else is lost."""
    trace = "".join(traceback.format_exception(exc))[-4000:]
    with session_scope() as session:
        run, stage = get_run(session, run_id), session.get(Stage, stage_id)
        failed = session.get(Proposal, stage.proposal_id)
        _drop_stage_episodes(session, run, stage.index)
        message = f"stage {stage.index} stopped: the reward program failed during training: {exc}"
        retry = Proposal(
            **failed.model_dump(exclude={"id", "status", "error", "created_at", "reward_code"}),
            reward_code=code or failed.reward_code,  # the code that ran (a reviewer's edit included)
            status=ProposalStatus.pending,
            error=f"{message}\n\n{trace}",
        )
        failed.status, failed.error = ProposalStatus.failed, f"{message}\n\n{trace}"
        session.add_all([failed, retry])
        session.delete(stage)
        session.flush()
        events.record(session, run_id, "proposal", {"proposal_id": retry.id, "status": retry.status})
        set_state(session, run, RunState.awaiting_review, error=f"{message}\n\n{trace}")
    events.announce(run_id)


def _give_up(session: Session, run: Run, stage: Stage, limit: int) -> None:
    """The stage lost its worker `limit` times: the run fails with the reason instead of a next attempt."""
    reason = (
        f"stage {stage.index} failed: its worker was lost {stage.attempts - 1} times (crashed or killed each time; "
        f"limit LEARNINGFLOW_STAGE_MAX_ATTEMPTS={limit}); see the worker logs"
    )
    stage.state, stage.error = StageState.failed, reason
    session.add(stage)
    set_state(session, run, RunState.failed, error=reason)


def _stage_failed(run_id: int, stage_id: int, exc: Exception) -> None:
    """Anything else broke the stage (not the reward, not the database): the run fails with the reason."""
    with session_scope() as session:
        run, stage = get_run(session, run_id), session.get(Stage, stage_id)
        stage.state, stage.error = StageState.failed, f"{type(exc).__name__}: {exc}"
        session.add(stage)
        set_state(session, run, RunState.failed, error=f"stage {stage.index} failed: {type(exc).__name__}: {exc}")
    events.announce(run_id)
