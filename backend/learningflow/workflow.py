"""The run state machine: create, plan, review (approve / edit / reject), train a stage, finish.

Every transition is one database transaction; follow-up work is handed to a Dispatcher
(Celery in production) after the commit, so no task ever waits for a person.
"""

from __future__ import annotations

import difflib
import traceback
from dataclasses import asdict
from pathlib import Path
from types import SimpleNamespace
from typing import Protocol, TypeVar

from sqlalchemy import insert, update
from sqlalchemy.exc import OperationalError
from sqlmodel import Session, col, delete, select

from learningflow import events, leases
from learningflow.agents.memory import Analysis, Memory, ReviewerNote, RewardVersion, summarize_stage
from learningflow.agents.ranking import ShortEvaluation
from learningflow.agents.registry import get_team
from learningflow.agents.sandbox.errors import RewardCodeError, RewardRuntimeError
from learningflow.agents.sandbox.program import code_hash
from learningflow.agents.team import PlanningContext, PlanningPaused, plan_proposal
from learningflow.reports import rollup
from learningflow.rl.presets import fixed_draft, get_preset, stage_eps, stage_kwargs
from learningflow.rl.recording import EpisodeRecord
from learningflow.rl.trainer import StageSpec, train_stage
from learningflow.schemas import RunCreate
from learningflow.settings import get_settings
from learningflow.sim.scenarios import default_reward_code
from learningflow.store.db import session_scope
from learningflow.store.models import (
    AgentCall,
    ApprovalMode,
    Checkpoint,
    Decision,
    Episode,
    Proposal,
    ProposalStatus,
    Run,
    RunControl,
    RunState,
    Stage,
    utcnow,
)

Row = TypeVar("Row")


class WorkflowError(Exception):
    status_code = 400


class NotFound(WorkflowError):
    status_code = 404


class Conflict(WorkflowError):
    status_code = 409


class Dispatcher(Protocol):
    """Where follow-up work goes (a Celery queue in production)."""

    def plan(self, run_id: int) -> None: ...

    def train(self, run_id: int, stage_index: int) -> None: ...


def unified_diff(old: str, new: str, old_name: str = "active", new_name: str = "proposed") -> str:
    return "".join(difflib.unified_diff(old.splitlines(True), new.splitlines(True), old_name, new_name))


TERMINAL_STATES = {RunState.done, RunState.failed, RunState.stopped}


def needs_person(run: Run, proposal: Proposal) -> bool:
    """Whether the run's approval policy leaves this proposal to a person."""
    if run.approval_mode == ApprovalMode.auto:
        return False
    if run.approval_mode == ApprovalMode.auto_curriculum:  # only a changed reward needs review
        return code_hash(proposal.reward_code) != code_hash(run.active_reward_code)
    return True


def set_state(session: Session, run: Run, state: RunState, error: str = "") -> None:
    """Move `run` to `state` inside the caller's transaction and record the 'state' event the UI follows."""
    run.state = state
    run.error = error
    run.updated_at = utcnow()
    session.add(run)
    live = {"state": state, "error": error, "control": run.control, "approval_mode": run.approval_mode}
    events.record(session, run.id, "state", {**live, **progress(run)})


def progress(run: Run) -> dict:
    return {
        "episodes_done": run.episodes_done,
        "total_episodes": run.total_episodes,
        "stages_done": run.stages_done,
        "total_stages": total_stages(run),
    }


def total_stages(run: Run) -> int:
    return -(-run.total_episodes // run.stage_episodes)


def stage_done(run_id: int, stage_index: int) -> bool:
    """Whether a stage finished training (its checkpoint exists)."""
    with session_scope() as session:
        stage = session.exec(select(Stage).where(Stage.run_id == run_id, Stage.index == stage_index)).first()
        return stage is not None and stage.state == "done"


def get_row(session: Session, table: type[Row], row_id: int, what: str) -> Row:
    """The row of `table` with this id, or NotFound naming it ("proposal 7 does not exist")."""
    row = session.get(table, row_id)
    if row is None:
        raise NotFound(f"{what} {row_id} does not exist")
    return row


def get_run(session: Session, run_id: int) -> Run:
    return get_row(session, Run, run_id, "run")


def create_run(data: RunCreate, dispatcher: Dispatcher) -> Run:
    with session_scope() as session:
        run = Run(
            name=data.name or f"{data.scenario} run",
            scenario=data.scenario,
            agent_team=data.agent_team,
            total_episodes=data.total_episodes,
            stage_episodes=data.stage_episodes,
            approval_mode=data.approval_mode,
            seed=data.seed,
            method=data.method,
            algorithm=data.algorithm,
            reward_candidates=data.reward_candidates,
            rank_episodes=data.rank_episodes,
            reward_interval=data.reward_interval,
            eps_schedule=data.eps_schedule.model_dump(),
            active_reward_code=default_reward_code(data.scenario),
        )
        session.add(run)
        session.flush()
        set_state(session, run, RunState.planning)
    events.announce(run.id)
    dispatcher.plan(run.id)
    return run


def build_memory(session: Session, run: Run) -> Memory:
    """Assemble the run memory from the stored stages, episodes, proposals and decisions."""
    memory = Memory(scenario=run.scenario)
    stages = session.exec(
        select(Stage).where(Stage.run_id == run.id, Stage.state == "done").order_by(Stage.index)
    ).all()
    for stage in stages:
        proposal = session.get(Proposal, stage.proposal_id)
        rows = session.exec(select(Episode).where(Episode.run_id == run.id, Episode.stage_index == stage.index)).all()
        eps = [{"outcome": e.outcome, "ret": e.ret, "components": e.components, "cell": e.cell} for e in rows]
        decision = session.exec(
            select(Decision).where(Decision.proposal_id == stage.proposal_id, Decision.action != "reject")
        ).first()
        final = decision.final_code if decision else proposal.reward_code
        edited = decision is not None and decision.action == "edit_approve"
        digest = code_hash(final)
        memory.stages.append(summarize_stage(stage.index, proposal.curriculum_cell, eps, digest))
        if not memory.reward_versions or memory.reward_versions[-1].code_hash != digest:  # a new program only
            memory.reward_versions.append(
                RewardVersion(
                    stage_index=stage.index,
                    code=final,
                    code_hash=digest,
                    author=f"reviewer {decision.actor}" if edited else proposal.team_label,
                )
            )
    for proposal, decision in session.exec(
        select(Proposal, Decision)
        .where(Decision.proposal_id == Proposal.id, Proposal.run_id == run.id)
        .order_by(Decision.id)
    ).all():
        if decision.actor != "auto":
            edited = decision.action == "edit_approve"
            memory.feedback.append(
                ReviewerNote(
                    reviewer=decision.actor,
                    action=decision.action,
                    comment=decision.comment,
                    stage_index=proposal.stage_index,
                    edited=edited,
                    edit_diff=unified_diff(proposal.reward_code, decision.final_code) if edited else "",
                )
            )
        if proposal.curriculum_analysis or proposal.reward_analysis:
            analysis = Analysis(proposal.stage_index, proposal.curriculum_analysis, proposal.reward_analysis)
            memory.analyses.append(analysis)
    return memory


def plan(run_id: int, dispatcher: Dispatcher) -> Proposal | None:
    """One planning round for a run in the planning state; idempotent (no double proposals).

    A provider failure after its retries (or a broken sandbox) pauses the run with the reason in
    run.error; the calls made so far are stored and `control_run(..., "resume")` plans again.
    """
    with session_scope() as session:
        run = get_run(session, run_id)
        if run.state != RunState.planning:
            return None
        memory = build_memory(session, run)
        preset = get_preset(run.method)
        planned = preset.plans_at(run.stages_done, total_stages(run))
        ctx = PlanningContext(
            scenario=run.scenario,
            stage_index=run.stages_done,
            total_stages=total_stages(run),
            memory=memory,
            active_reward_code=run.active_reward_code,
            eps=stage_eps(run.method, run.stages_done, run.eps_schedule),
            with_analysis=preset.with_analysis,
            reward_due=preset.revises_reward_at(
                run.stages_done, total_stages(run), run.stage_episodes, run.reward_interval
            ),
            reward_candidates=run.reward_candidates,
        )
        ranker = _ranker(session, run) if run.reward_candidates > 1 else None
        agent_team = run.agent_team
    try:
        team = get_team(agent_team)
    except Exception as exc:  # bad LLM settings: the person fixes the environment and resumes
        return _pause(run_id, f"agent team {agent_team!r} cannot be set up: {exc}", [], agent_team)
    try:
        with leases.Heartbeat.planning(run_id):  # the recovery sweep re-queues only a silent round
            draft = plan_proposal(ctx, team, ranker) if planned else fixed_draft(preset, ctx)
    except PlanningPaused as exc:
        return _pause(run_id, exc.reason, exc.calls, team.label)
    with session_scope() as session:
        run = get_run(session, run_id)
        if run.state != RunState.planning:  # someone else planned meanwhile
            return None
        session.exec(
            update(Proposal)
            .where(col(Proposal.run_id) == run_id, col(Proposal.status) == ProposalStatus.pending)
            .values(status=ProposalStatus.stale)
        )
        proposal = Proposal(
            run_id=run_id,
            stage_index=run.stages_done,
            team_label=team.label,
            status=ProposalStatus.failed if draft.error else ProposalStatus.pending,
            curriculum_cell=draft.cell,
            curriculum_analysis=draft.curriculum_analysis,
            curriculum_rationale=draft.curriculum_rationale,
            reward_analysis=draft.reward_analysis,
            reward_code=draft.reward_code,
            base_reward_code=run.active_reward_code,
            error=draft.error,
            candidates=[asdict(c) for c in draft.candidates],
        )
        session.add(proposal)
        session.flush()
        _store_calls(session, run_id, proposal.id, draft.calls, team.label)
        events.record(session, run_id, "proposal", {"proposal_id": proposal.id, "status": proposal.status})
        automatic = proposal.status == ProposalStatus.pending and (not planned or not needs_person(run, proposal))
        if run.control == RunControl.stop:
            _stop(session, run)
            automatic = False
        elif run.control == RunControl.pause:
            run.control = RunControl.none
            set_state(session, run, RunState.paused, error=draft.error)
            automatic = False
        else:
            set_state(session, run, RunState.awaiting_review, error=draft.error)
    events.announce(run_id)
    if automatic:
        approve(proposal.id, actor="auto", dispatcher=dispatcher)
    return proposal


def _stop(session: Session, run: Run) -> None:
    """End the run now; its undecided proposals can no longer be acted on."""
    session.exec(
        update(Proposal)
        .where(col(Proposal.run_id) == run.id, col(Proposal.status) == ProposalStatus.pending)
        .values(status=ProposalStatus.stale)
    )
    run.control = RunControl.none
    set_state(session, run, RunState.stopped)


def _pending_for_now(session: Session, run: Run) -> Proposal | None:
    return session.exec(
        select(Proposal).where(
            Proposal.run_id == run.id,
            Proposal.status == ProposalStatus.pending,
            Proposal.stage_index == run.stages_done,
        )
    ).first()


def set_approval_mode(run_id: int, mode: ApprovalMode, actor: str, dispatcher: Dispatcher) -> Run:
    """Change the approval policy of a living run; a pending proposal the new policy automates is approved."""
    with session_scope() as session:
        run = get_run(session, run_id)
        if run.state in TERMINAL_STATES:
            raise Conflict(f"run {run_id} is {run.state}; the approval policy of an ended run cannot change")
        previous, run.approval_mode = run.approval_mode, mode
        audit = {"action": "policy", "actor": actor, "approval_mode": mode, "previous": previous}
        events.record(session, run.id, "control", audit)
        pending = _pending_for_now(session, run) if run.state == RunState.awaiting_review else None
        automate = pending.id if pending is not None and not needs_person(run, pending) else None
        set_state(session, run, RunState(run.state), run.error)
    events.announce(run_id)
    if automate:
        approve(automate, actor="auto", dispatcher=dispatcher)
    return run


def control_run(run_id: int, action: str, actor: str, dispatcher: Dispatcher) -> Run:
    """Pause, resume or stop: at once while the run waits for a person, else at the next stage boundary."""
    replan = automate = None
    with session_scope() as session:
        run = get_run(session, run_id)
        if run.state in TERMINAL_STATES:
            raise Conflict(f"run {run_id} is {run.state}; it cannot be paused, resumed or stopped")
        waiting = run.state in (RunState.awaiting_review, RunState.paused)
        if action == "pause":
            if run.state == RunState.paused or run.control == RunControl.pause:
                raise Conflict(f"run {run_id} is already paused (or pausing at the next stage boundary)")
            if waiting:
                set_state(session, run, RunState.paused, run.error)
            else:
                run.control = RunControl.pause
        elif action == "stop":
            if waiting:
                _stop(session, run)
            else:
                run.control = RunControl.stop
        elif action == "resume":
            if run.state != RunState.paused and run.control != RunControl.pause:
                raise Conflict(f"run {run_id} is {run.state}, not paused; nothing to resume")
            run.control = RunControl.none
            if run.state == RunState.paused:
                pending = _pending_for_now(session, run)
                if pending is None:
                    set_state(session, run, RunState.planning)
                    replan = True
                else:
                    set_state(session, run, RunState.awaiting_review, run.error)
                    automate = pending.id if not needs_person(run, pending) else None
        else:
            raise WorkflowError(f"unknown action {action!r}; use pause, resume or stop")
        session.add(run)
        events.record(session, run.id, "control", {"action": action, "actor": actor, "requested": run.control})
        set_state(session, run, RunState(run.state), run.error)
    events.announce(run_id)
    if replan:
        dispatcher.plan(run_id)
    if automate:
        approve(automate, actor="auto", dispatcher=dispatcher)
    return run


def _ranker(session: Session, run: Run) -> ShortEvaluation:
    """The short evaluation ranking K reward candidates, from the run's latest checkpoint."""
    previous = session.exec(
        select(Checkpoint).where(Checkpoint.run_id == run.id, Checkpoint.stage_index == run.stages_done - 1)
    ).first()
    return ShortEvaluation(
        scenario=run.scenario,
        checkpoint_in=Path(previous.path) if previous else None,
        episodes=run.rank_episodes,
        eps=0.0,
        seed=run.seed + 1000 * run.stages_done + 7,
    )


def _store_calls(session: Session, run_id: int, proposal_id: int | None, calls, label: str) -> None:
    for call in calls:
        reply = call.reply
        session.add(
            AgentCall(
                run_id=run_id,
                proposal_id=proposal_id,
                role=call.role,
                provider=reply.provider if reply else label,
                model=reply.model if reply else "",
                prompt=call.prompt,
                response=reply.text if reply else "",
                parsed=call.parsed,
                latency_ms=reply.latency_ms if reply else 0.0,
                prompt_tokens=reply.prompt_tokens if reply else 0,
                completion_tokens=reply.completion_tokens if reply else 0,
                cost_usd=reply.cost_usd if reply else 0.0,
                error=call.error,
            )
        )


def _pause(run_id: int, reason: str, calls, label: str) -> None:
    """Park a planning run in `paused` with a reason for a person; the calls so far are kept."""
    with session_scope() as session:
        run = get_run(session, run_id)
        if run.state != RunState.planning:
            return None
        _store_calls(session, run_id, None, calls, label)
        set_state(session, run, RunState.paused, error=reason)
    events.announce(run_id)
    return None


def _claim_pending(session: Session, proposal_id: int, new_status: ProposalStatus) -> tuple[Proposal, Run]:
    """Move a pending proposal to its decided status atomically, or raise a clear 404/409."""
    proposal = get_row(session, Proposal, proposal_id, "proposal")
    run = get_run(session, proposal.run_id)
    if proposal.status == ProposalStatus.pending and (
        proposal.stage_index != run.stages_done or run.state in TERMINAL_STATES
    ):
        proposal.status = ProposalStatus.stale
        session.add(proposal)
    if proposal.status == ProposalStatus.pending and run.state == RunState.paused:
        raise Conflict(f"run {run.id} is paused; resume it before deciding proposal {proposal_id}")
    if proposal.status != ProposalStatus.pending:
        raise Conflict(
            f"proposal {proposal_id} is {proposal.status}, not pending; only a pending proposal can be decided"
        )
    claimed = session.exec(
        update(Proposal)
        .where(col(Proposal.id) == proposal_id, col(Proposal.status) == ProposalStatus.pending)
        .values(status=new_status)
    )
    if claimed.rowcount != 1:
        raise Conflict(f"proposal {proposal_id} was decided by someone else a moment ago")
    session.refresh(proposal)
    return proposal, run


def approve(
    proposal_id: int, actor: str, dispatcher: Dispatcher, reward_code: str | None = None, comment: str = ""
) -> Stage:
    """Approve (optionally with edited code): record the decision, activate the reward, queue training."""
    from learningflow.agents.sandbox import RewardCodeError, compile_reward

    edited = reward_code is not None and reward_code.strip() != ""
    if edited:
        try:
            compile_reward(reward_code)
        except RewardCodeError as exc:
            raise WorkflowError(f"edited reward code is rejected: {exc}") from None
    with session_scope() as session:
        proposal, run = _claim_pending(session, proposal_id, ProposalStatus.approved)
        final = reward_code if edited else proposal.reward_code
        session.add(
            Decision(
                run_id=run.id,
                proposal_id=proposal.id,
                action="edit_approve" if edited else "approve",
                actor=actor,
                comment=comment,
                code_hash=code_hash(final),
                proposed_code=proposal.reward_code,
                final_code=final,
                diff=unified_diff(proposal.reward_code, final, "proposed", "final"),
            )
        )
        stage = Stage(run_id=run.id, index=run.stages_done, proposal_id=proposal.id, heartbeat_at=utcnow())
        session.add(stage)
        run.active_reward_code = final
        run.active_cell = proposal.curriculum_cell
        events.record(session, run.id, "decision", {"proposal_id": proposal.id, "action": "approve", "actor": actor})
        set_state(session, run, RunState.training)
    events.announce(run.id)
    dispatcher.train(run.id, stage.index)
    return stage


def reject(proposal_id: int, actor: str, comment: str, dispatcher: Dispatcher) -> Decision:
    """Reject with a comment; the agents re-plan with it in their prompts."""
    with session_scope() as session:
        proposal, run = _claim_pending(session, proposal_id, ProposalStatus.rejected)
        decision = Decision(
            run_id=run.id,
            proposal_id=proposal.id,
            action="reject",
            actor=actor,
            comment=comment,
            code_hash=code_hash(proposal.reward_code),
            proposed_code=proposal.reward_code,
        )
        session.add(decision)
        events.record(session, run.id, "decision", {"proposal_id": proposal.id, "action": "reject", "actor": actor})
        set_state(session, run, RunState.planning)
    events.announce(run.id)
    dispatcher.plan(run.id)
    return decision


def _episode_sink(run_id: int, stage_index: int, eps: float):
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


def run_stage(run_id: int, stage_index: int, dispatcher: Dispatcher) -> None:
    """Train one approved stage; idempotent: a rerun replaces a half-written stage, a done one is skipped."""
    settings = get_settings()
    with session_scope() as session:
        run = get_run(session, run_id)
        stage = session.exec(select(Stage).where(Stage.run_id == run_id, Stage.index == stage_index)).first()
        if stage is None or run.state != RunState.training or not leases.claim_stage(session, stage.id):
            return  # done, held by a live worker, or the run moved on: a duplicate message does nothing
        session.refresh(stage)
        proposal = session.get(Proposal, stage.proposal_id)
        decision = session.exec(
            select(Decision).where(Decision.proposal_id == proposal.id, Decision.action != "reject")
        ).one()
        previous = session.exec(
            select(Checkpoint).where(Checkpoint.run_id == run_id, Checkpoint.stage_index == stage_index - 1)
        ).first()
        _drop_stage_episodes(session, run, stage_index)
        stage.state, stage.started_at = "running", utcnow()
        session.add(stage)
        remaining = run.total_episodes - run.episodes_done
        spec = StageSpec(
            scenario=run.scenario,
            reward_code=decision.final_code,
            cell=proposal.curriculum_cell,
            episodes=min(run.stage_episodes, remaining),
            first_episode=run.episodes_done,
            seed=run.seed + 1000 * stage_index,
            checkpoint_out=settings.checkpoints_dir / f"run{run_id}" / f"stage{stage_index}.zip",
            **stage_kwargs(
                run.method,
                run.algorithm,
                stage_index,
                total_stages(run),
                Path(previous.path) if previous else None,
                run.eps_schedule,
            ),
        )
    try:
        with leases.Heartbeat.stage(stage.id):
            result = train_stage(spec, _episode_sink(run_id, stage_index, spec.eps))
    except (RewardRuntimeError, RewardCodeError) as exc:
        _reward_failed(run_id, stage.id, exc, spec.reward_code)
        return
    except OperationalError:  # the database went away: not the stage's fault; the task retries with backoff
        leases.release(stage.id)
        raise
    except Exception as exc:
        with session_scope() as session:
            run, stage = get_run(session, run_id), session.get(Stage, stage.id)
            stage.state, stage.error = "failed", f"{type(exc).__name__}: {exc}"
            session.add(stage)
            set_state(session, run, RunState.failed, error=f"stage {stage_index} failed: {type(exc).__name__}: {exc}")
        events.announce(run_id)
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
            )
        )
        stage.state, stage.episodes, stage.finished_at = "done", result.episodes, utcnow()
        session.add(stage)
        run.episodes_done += result.episodes
        run.timesteps_done = result.timesteps
        run.stages_done += 1
        replan = False
        if run.episodes_done >= run.total_episodes:
            set_state(session, run, RunState.done)
        elif run.control == RunControl.stop:  # the stage boundary is the safe point for a requested stop / pause
            _stop(session, run)
        elif run.control == RunControl.pause:
            run.control = RunControl.none
            set_state(session, run, RunState.paused)
        else:
            set_state(session, run, RunState.planning)
            replan = True
    events.announce(run_id)
    if replan:
        dispatcher.plan(run_id)
