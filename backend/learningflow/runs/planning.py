"""Planning rounds: create a run, ask the agent team (or the preset's fixed plan) for the next proposal."""

from __future__ import annotations

from dataclasses import asdict
from pathlib import Path

from sqlalchemy import update
from sqlmodel import Session, col, select

from learningflow import events, leases
from learningflow.agents.registry import get_team
from learningflow.agents.team import PlanningContext, PlanningPaused, ProposalDraft, plan_proposal
from learningflow.rl.ranking import ShortEvaluation
from learningflow.rl.schedule import RunSchedule
from learningflow.runs.dispatch import Dispatcher
from learningflow.runs.errors import get_run
from learningflow.runs.memory import build_memory
from learningflow.runs.recovery import AUTO, after_failure
from learningflow.runs.review import approve
from learningflow.runs.state import at_boundary, needs_person, set_state
from learningflow.runs.training import checkpoint_path
from learningflow.schemas import RunCreate
from learningflow.sim.scenarios import default_reward_code
from learningflow.store.db import session_scope
from learningflow.store.models import AgentCall, Checkpoint, Proposal, ProposalStatus, Run, RunControl, RunState


def create_run(data: RunCreate, dispatcher: Dispatcher) -> Run:
    """Store a new run and queue its first planning round."""
    with session_scope() as session:
        run = new_run(session, data)
    events.announce(run.id)
    dispatcher.plan(run.id)
    return run


def new_run(session: Session, data: RunCreate, experiment_id: int | None = None) -> Run:
    """Add a run in the planning state to the caller's transaction (its planning round is the caller's to queue)."""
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
        selection=data.selection.model_dump(),
        n_envs=data.n_envs,
        active_reward_code=default_reward_code(data.scenario),
        experiment_id=experiment_id,
    )
    session.add(run)
    session.flush()
    set_state(session, run, RunState.planning)
    return run


def plan(run_id: int, dispatcher: Dispatcher) -> Proposal | None:
    """One planning round for a run in the planning state; idempotent (no double proposals).

    A provider failure after its retries (or a broken sandbox) pauses the run with the reason in
    run.error; the calls made so far are stored and `control_run(..., "resume")` plans again.
    """
    with session_scope() as session:
        run = get_run(session, run_id)
        if run.state != RunState.planning:
            return None
        schedule = RunSchedule.of(run)
        stage_index = run.stages_done
        planned = schedule.plans_at(stage_index)
        ctx = PlanningContext(
            scenario=run.scenario,
            stage_index=stage_index,
            total_stages=schedule.total_stages,
            memory=build_memory(session, run),
            active_reward_code=run.active_reward_code,
            eps=schedule.eps_at(stage_index),
            with_analysis=schedule.preset.with_analysis,
            reward_due=schedule.reward_due(stage_index),
            reward_candidates=run.reward_candidates,
        )
        ranker = _ranker(session, run, schedule) if run.reward_candidates > 1 else None
        agent_team = run.agent_team
    try:
        team = get_team(agent_team)
    except Exception as exc:  # bad LLM settings: the person fixes the environment and resumes
        return _pause(run_id, f"agent team {agent_team!r} cannot be set up: {exc}", [], agent_team)
    try:
        with leases.Heartbeat.planning(run_id):  # the recovery sweep re-queues only a silent round
            draft = plan_proposal(ctx, team, ranker) if planned else fixed_draft(schedule, ctx)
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
            rehearsal=draft.rehearsal,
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
        store_calls(session, run_id, proposal.id, draft.calls, team.label)
        events.record(session, run_id, "proposal", {"proposal_id": proposal.id, "status": proposal.status})
        retry_in = None
        if draft.error and run.control == RunControl.none:  # a requested pause or stop is honoured first
            retry_in = after_failure(session, run, proposal)
            automatic = False
        else:
            automatic = proposal.status == ProposalStatus.pending and (not planned or not needs_person(run, proposal))
            automatic = at_boundary(session, run, RunState.awaiting_review, error=draft.error) and automatic
    events.announce(run_id)
    if automatic:
        approve(proposal.id, actor=AUTO, dispatcher=dispatcher)
    if retry_in is not None:
        dispatcher.plan(run_id, delay_s=retry_in)
    return proposal


def fixed_draft(schedule: RunSchedule, ctx: PlanningContext) -> ProposalDraft:
    """The proposal of a stage the agents do not plan: the active reward on the target task mix."""
    preset = schedule.preset
    why = (
        "vanilla preset: the manual reward on the target task mix, no agents"
        if not preset.agents
        else f"{preset.label}: the reward stays fixed within a training; target task mix"
    )
    return ProposalDraft(
        cell="high/random",
        curriculum_analysis="",
        curriculum_rationale=why + " (every density, random motion; each episode picks one at random).",
        reward_analysis="",
        reward_code=ctx.active_reward_code,
        calls=[],
    )


def _ranker(session: Session, run: Run, schedule: RunSchedule) -> ShortEvaluation:
    """The short evaluation ranking K reward candidates, from the run's latest checkpoint, with the seed of
    the stage they are drawn for."""
    previous = session.exec(
        select(Checkpoint).where(Checkpoint.run_id == run.id, Checkpoint.stage_index == run.stages_done - 1)
    ).first()
    return ShortEvaluation(
        scenario=run.scenario,
        checkpoint_in=Path(previous.path) if previous else None,
        episodes=run.rank_episodes,
        eps=0.0,
        seed=schedule.stage_seed(run.seed, run.stages_done),
        keep_dir=checkpoint_path(run.id, run.stages_done).parent / "candidates" / f"stage{run.stages_done}",
    )


def store_calls(session: Session, run_id: int, proposal_id: int | None, calls, label: str) -> None:
    """Keep every agent call of a round (prompt, reply, parse, cost), succeeded or not."""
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
        store_calls(session, run_id, None, calls, label)
        set_state(session, run, RunState.paused, error=reason)
    events.announce(run_id)
    return None
