"""Plain-dict views of stored rows, shared by the JSON API, the pages and the reports."""

from __future__ import annotations

from sqlmodel import Session, select

from learningflow.reward.diff import unified_diff
from learningflow.rl.schedule import RunSchedule
from learningflow.runs.state import TERMINAL_STATES, open_failure, progress
from learningflow.sim.outcomes import OUTCOMES
from learningflow.store.models import AgentCall, Decision, Evaluation, Proposal, ProposalStatus, Run, RunEvent, RunState


def run_view(run: Run) -> dict:
    return {
        "id": run.id,
        "name": run.name,
        "experiment_id": run.experiment_id,
        "scenario": run.scenario,
        "method": run.method,
        "algorithm": run.algorithm,
        "agent_team": run.agent_team,
        "approval_mode": run.approval_mode,
        "state": run.state,
        "control": run.control,
        "error": run.error,
        "stage_episodes": run.stage_episodes,
        "reward_interval": run.reward_interval,
        "eps_schedule": (schedule := RunSchedule.of(run)).eps.model_dump(),
        "curriculum": schedule.preset.curriculum,  # False: eps is 1, every episode a target-mix cell
        "active_cell": run.active_cell,
        "timesteps_done": run.timesteps_done,
        "seed": run.seed,
        "n_envs": run.n_envs,
        "tags": list(run.tags or []),
        "notes": run.notes,
        "archived": run.archived,
        "created_at": run.created_at.isoformat(),
        **progress(run),
    }


def open_failure_id(session: Session, run: Run) -> int | None:
    """The id of the failed round a person can act on now (`runs.open_failure`), if any."""
    failed = open_failure(session, run)
    return failed.id if failed else None


def proposal_view(proposal: Proposal, run: Run, failure_id: int | None = None) -> dict:
    """A proposal with `stale` (the run moved on past the stage it was made for), `actionable` (pending, a
    reviewer may decide it now) and `recoverable` (the failed round `failure_id`, to re-plan or replace)."""
    moved_on = proposal.stage_index != run.stages_done or run.state in TERMINAL_STATES
    pending = proposal.status == ProposalStatus.pending
    stale = proposal.status == ProposalStatus.stale or (pending and moved_on)
    return {
        "id": proposal.id,
        "run_id": proposal.run_id,
        "stage_index": proposal.stage_index,
        "status": "stale" if stale else proposal.status,
        "stale": stale,
        "actionable": pending and not stale and run.state == RunState.awaiting_review,
        "recoverable": failure_id is not None and proposal.id == failure_id,
        "team_label": proposal.team_label,
        "curriculum_cell": proposal.curriculum_cell,
        "rehearsal": dict(proposal.rehearsal or {}),
        "curriculum_analysis": proposal.curriculum_analysis,
        "curriculum_rationale": proposal.curriculum_rationale,
        "reward_analysis": proposal.reward_analysis,
        "reward_code": proposal.reward_code,
        "base_reward_code": proposal.base_reward_code,
        "diff": unified_diff(proposal.base_reward_code, proposal.reward_code),
        **_reward_round(proposal, run),
        "candidates": list(getattr(proposal, "candidates", None) or []),
        "error": proposal.error,
        "created_at": proposal.created_at.isoformat(),
    }


def _reward_round(proposal: Proposal, run: Run) -> dict:
    """Whether the proposal's round wrote a reward program, and if not, the stage of the next revision."""
    schedule = RunSchedule.of(run)
    return {
        "reward_revised": schedule.reward_due(proposal.stage_index),
        "next_reward_stage": schedule.next_revision(proposal.stage_index),
    }


def decision_view(d: Decision) -> dict:
    return {
        "id": d.id,
        "proposal_id": d.proposal_id,
        "action": d.action,
        "actor": d.actor,
        "comment": d.comment,
        "code_hash": d.code_hash,
        "proposed_code": d.proposed_code,
        "final_code": d.final_code,
        "diff": d.diff,
        "proposed_cell": d.proposed_cell,
        "final_cell": d.final_cell,
        "eps": d.eps,
        "feedback": d.feedback or {},
        "changes": decision_changes(d),
        "created_at": d.created_at.isoformat(),
    }


def decision_changes(d: Decision) -> list[str]:
    """What a decision changed or asked for, one line each: the curriculum edit, the eps, the feedback."""
    lines = []
    if d.final_cell and d.final_cell != d.proposed_cell:
        lines.append(f"curriculum edited: {d.proposed_cell or '(none)'} → {d.final_cell}")
    if d.eps is not None:
        lines.append(f"eps set to {d.eps:g}")
    if d.final_code and d.final_code != d.proposed_code:
        lines.append("reward edited" if d.proposed_code else "reward written by the reviewer")
    feedback = d.feedback or {}
    if feedback.get("next_cell"):
        lines.append(f"next cell asked: {feedback['next_cell']}")
    lines += [f"{direction} {name}" for name, direction in (feedback.get("components") or {}).items()]
    return lines


def agent_call_view(c: AgentCall, with_text: bool = False) -> dict:
    view = c.model_dump(exclude={"prompt", "response"})
    view["created_at"] = c.created_at.isoformat()
    view["tokens"] = c.prompt_tokens + c.completion_tokens
    if with_text:
        view.update(prompt=c.prompt, response=c.response)
    return view


def latest_proposal(session: Session, run_id: int) -> Proposal | None:
    return session.exec(select(Proposal).where(Proposal.run_id == run_id).order_by(Proposal.id.desc())).first()


def proposals(session: Session, run_id: int) -> list[Proposal]:
    return list(session.exec(select(Proposal).where(Proposal.run_id == run_id).order_by(Proposal.id)).all())


def decisions(session: Session, run_id: int) -> list[Decision]:
    return list(session.exec(select(Decision).where(Decision.run_id == run_id).order_by(Decision.id)).all())


def agent_calls(session: Session, proposal_id: int) -> list[AgentCall]:
    return list(
        session.exec(select(AgentCall).where(AgentCall.proposal_id == proposal_id).order_by(AgentCall.id)).all()
    )


def run_agent_calls(session: Session, run_id: int) -> list[AgentCall]:
    return list(session.exec(select(AgentCall).where(AgentCall.run_id == run_id).order_by(AgentCall.id)).all())


def audit_trail(session: Session, run_id: int) -> list[dict]:
    """Every decision and every control (policy change, pause, resume, stop): who, when, what, hash, comment."""
    rows = [
        {
            "when": d.created_at.isoformat(),
            "actor": d.actor,
            "action": d.action,
            "proposal_id": d.proposal_id,
            "code_hash": d.code_hash,
            "comment": d.comment,
            "diff": d.diff,
            "changes": decision_changes(d),
        }
        for d in decisions(session, run_id)
    ]
    controls = session.exec(
        select(RunEvent).where(RunEvent.run_id == run_id, RunEvent.kind == "control").order_by(RunEvent.id)
    ).all()
    for e in controls:
        p = e.payload
        what = f"policy → {p.get('approval_mode')}" if p.get("action") == "policy" else p.get("action", "")
        if p.get("requested"):
            what += " (at the next stage boundary)"
        rows.append(
            {
                "when": e.created_at.isoformat(),
                "actor": p.get("actor", ""),
                "action": what,
                "proposal_id": None,
                "code_hash": "",
                "comment": "",
                "diff": "",
                "changes": [],
            }
        )
    return sorted(rows, key=lambda r: r["when"])


def evaluation_view(session: Session, run_id: int) -> dict | None:
    """The run's latest stored S/C/TO matrix in the paper's Table I layout: a row per scenario, S/C/TO per density."""
    from learningflow.sim.curriculum import DENSITIES

    row = session.exec(select(Evaluation).where(Evaluation.run_id == run_id).order_by(Evaluation.id.desc())).first()
    if row is None:
        return None
    densities = [d for d in DENSITIES if any(c["density"] == d for c in row.cells)]
    rows = []
    for scenario in dict.fromkeys(c["scenario"] for c in row.cells):
        cells = {c["density"]: c for c in row.cells if c["scenario"] == scenario}
        rows.append(
            {
                "scenario": scenario,
                "cells": [
                    {o: round(100 * cells[d][o] / cells[d]["episodes"], 1) for o in OUTCOMES}
                    if d in cells and cells[d]["episodes"]
                    else None
                    for d in densities
                ],
            }
        )
    return {
        "densities": densities,
        "rows": rows,
        "algorithm": row.algorithm,
        "episodes_per_cell": row.episodes_per_cell,
        "checkpoint": row.checkpoint,
        "created_at": row.created_at.isoformat(),
    }
