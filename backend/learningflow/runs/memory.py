"""The agents' memory of a run, assembled from what is stored: stages, episodes, proposals, decisions."""

from __future__ import annotations

from sqlmodel import Session, col, select

from learningflow.agents.memory import (
    Analysis,
    Memory,
    PreferenceNote,
    ReviewerNote,
    RewardVersion,
    summarize_stage,
)
from learningflow.reward import code_hash, unified_diff
from learningflow.store.models import (
    Decision,
    DecisionAction,
    Episode,
    Preference,
    Proposal,
    Replay,
    Run,
    Stage,
    StageState,
)


def approval_of(session: Session, proposal_id: int) -> Decision | None:
    """The decision that approved a proposal (as proposed or edited), if any."""
    approvals = (DecisionAction.approve, DecisionAction.edit_approve)
    return session.exec(
        select(Decision).where(Decision.proposal_id == proposal_id, col(Decision.action).in_(approvals))
    ).first()


def build_memory(session: Session, run: Run) -> Memory:
    """Assemble the run memory from the stored stages, episodes, proposals and decisions."""
    memory = Memory(scenario=run.scenario)
    stages = session.exec(
        select(Stage).where(Stage.run_id == run.id, Stage.state == StageState.done).order_by(Stage.index)
    ).all()
    for stage in stages:
        proposal = session.get(Proposal, stage.proposal_id)
        rows = session.exec(select(Episode).where(Episode.run_id == run.id, Episode.stage_index == stage.index)).all()
        eps = [{"outcome": e.outcome, "ret": e.ret, "components": e.components, "cell": e.cell} for e in rows]
        decision = approval_of(session, stage.proposal_id)
        final = decision.final_code if decision else proposal.reward_code
        edited = decision is not None and final != proposal.reward_code  # the reviewer wrote the code
        digest = code_hash(final)
        cell = (decision.final_cell if decision else "") or proposal.curriculum_cell  # a reviewer's choice wins
        memory.stages.append(summarize_stage(stage.index, cell, eps, digest))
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
            approved = decision.action in (DecisionAction.approve, DecisionAction.edit_approve)
            edited = approved and decision.final_code != proposal.reward_code
            chose_cell = approved and decision.final_cell not in ("", proposal.curriculum_cell)
            memory.feedback.append(
                ReviewerNote(
                    reviewer=decision.actor,
                    action=decision.action,
                    comment=decision.comment,
                    stage_index=proposal.stage_index,
                    edited=edited,
                    edit_diff=unified_diff(proposal.reward_code, decision.final_code) if edited else "",
                    proposed_cell=proposal.curriculum_cell,
                    chosen_cell=decision.final_cell if chose_cell else "",
                    eps=decision.eps,
                    next_cell=decision.feedback.get("next_cell") or "",
                    components=dict(decision.feedback.get("components") or {}),
                )
            )
        if proposal.curriculum_analysis or proposal.reward_analysis:
            analysis = Analysis(proposal.stage_index, proposal.curriculum_analysis, proposal.reward_analysis)
            memory.analyses.append(analysis)
    for preference in session.exec(select(Preference).where(Preference.run_id == run.id).order_by(Preference.id)):
        better, worse = session.get(Replay, preference.better_id), session.get(Replay, preference.worse_id)
        memory.preferences.append(
            PreferenceNote(
                reviewer=preference.actor,
                better=describe_episode(better),
                worse=describe_episode(worse),
                tags=tuple(preference.tags),
                comment=preference.comment,
            )
        )
    return memory


def describe_episode(replay: Replay) -> str:
    """A recorded episode in a line: whose policy played it, where, and how it ended."""
    who = (
        f"reward candidate {replay.candidate} of the stage-{replay.stage_index} round"
        if replay.proposal_id is not None
        else f"stage {replay.stage_index}"
    )
    return f"{who}, {replay.cell}, seed {replay.seed}, {replay.outcome}"
