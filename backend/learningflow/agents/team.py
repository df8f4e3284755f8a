"""The planning round of the paper's equations (10) and (11), shared by every agent team.

Reflectors turn memory into feedback (P_f); analysis agents (optional: the "w/o AP" ablation)
write key points from the history and their previous analysis (A_n -> A_{n+1}); generation
agents answer in a fixed format that is decoded (D_C, D_R) and checked here, with bounded
re-asks that feed the error back. K reward candidates can be drawn and ranked.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from typing import Protocol

from learningflow.agents.decoding import CurriculumChoice, DecodeError, decode_curriculum
from learningflow.agents.memory import Memory
from learningflow.agents.prompts import render, select
from learningflow.agents.providers import ProviderError
from learningflow.reward import (
    RewardCodeError,
    SandboxEnvironmentError,
    check_reward,
    compile_reward,
    extract_reward_code,
)
from learningflow.sim.curriculum import DENSITIES, MOTION_MODES, all_cell_keys
from learningflow.sim.reward_state import accessible_variables_listing
from learningflow.sim.scenarios import get_scenario

PREVIOUS_REWARD_VERSIONS = 2  # earlier reward programs quoted in full in the reward reflection
PREFERENCES_SHOWN = 10  # the reviewer's latest episode comparisons quoted in the reflections (tags: all counted)
# Said above an LLM's reward analysis when its program is the active one: whatever the analysis lists, nothing changed.
KEPT_BY_RANKING = (
    "**Kept:** the short evaluation ranked the active reward first among the candidates; the revision analysed "
    "below was not adopted."
)
UNCHANGED = "**Unchanged:** the proposed reward is identical to the active reward; no adjustment below was made."


@dataclass
class PlanningContext:
    """Everything one planning round may use."""

    scenario: str
    stage_index: int
    total_stages: int
    memory: Memory
    active_reward_code: str
    eps: float
    with_analysis: bool = True
    reward_due: bool = True  # False: only the curriculum is re-planned; the active reward stays (N_R > N_C)
    max_reasks: int = 2  # re-asks after a decode or sandbox failure, per generation
    reward_candidates: int = 1  # K reward programs drawn per round (Eureka samples 16)
    dry_run: bool = True  # check each reward program in the limited child process


@dataclass
class AgentReply:
    """One answer of a responder, with its cost figures."""

    text: str
    provider: str
    model: str = ""
    prompt_tokens: int = 0
    completion_tokens: int = 0
    cost_usd: float = 0.0
    latency_ms: float = 0.0


@dataclass
class AgentCallRecord:
    """Every call is kept: role, rendered prompt, raw reply, parsed result, error."""

    role: str
    prompt: str
    reply: AgentReply | None
    parsed: dict = field(default_factory=dict)
    error: str = ""


@dataclass
class RewardCandidate:
    """One reward program of a round: its checks, and its short evaluation when K > 1."""

    index: int
    code: str = ""
    error: str = ""  # why it was rejected after the re-asks ("" = valid)
    warnings: list[str] = field(default_factory=list)
    component_ranges: dict[str, list[float]] = field(default_factory=dict)
    evaluation: dict = field(default_factory=dict)  # {"success", "collision", "timeout", "episodes", "score"}
    rank: int | None = None  # 1 = best; None when not ranked


@dataclass
class ProposalDraft:
    cell: str
    curriculum_analysis: str
    curriculum_rationale: str
    reward_analysis: str
    reward_code: str
    calls: list[AgentCallRecord]
    error: str = ""
    candidates: list[RewardCandidate] = field(default_factory=list)
    rehearsal: dict = field(default_factory=dict)  # rl.curriculum.Rehearsal as JSON ({}: none)


class PlanningPaused(Exception):
    """The round cannot go on for a reason outside the agents' answers (provider down, sandbox broken).

    `reason` is meant for a person; `calls` are the calls made so far (kept, nothing lost).
    """

    def __init__(self, reason: str, calls: list[AgentCallRecord]):
        super().__init__(reason)
        self.reason = reason
        self.calls = calls


class Responder(Protocol):
    """Answers one role's prompt: an LLM provider adapter or the offline rule-based team."""

    label: str
    is_llm: bool

    def respond(self, role: str, prompt: str, ctx: PlanningContext, inputs: dict) -> AgentReply: ...


# Ranks valid reward programs by a short evaluation: codes in, one evaluation dict per code out.
Ranker = Callable[[Sequence[str], str], list[dict]]


def prompt_context(ctx: PlanningContext) -> dict:
    """Memory and scenario as template variables; switching scenario changes only its description."""
    spec = get_scenario(ctx.scenario)
    memory = ctx.memory
    previous = memory.last_analysis
    return {
        "scenario_description": spec.description,
        "densities": list(DENSITIES),
        "motion_modes": list(MOTION_MODES),
        "vehicle_counts": spec.vehicle_counts,
        "cells": all_cell_keys(),
        "eps": ctx.eps,
        "max_steps": spec.max_steps,
        "variables_listing": accessible_variables_listing(),
        "stage_index": ctx.stage_index,
        "total_stages": ctx.total_stages,
        "stages": [asdict(s) for s in memory.stages],
        "reviewer_notes": [{**asdict(n), "structured": n.structured} for n in memory.feedback],
        "preferences": [asdict(p) for p in memory.preferences[-PREFERENCES_SHOWN:]],
        "preference_tags": memory.preference_tags,
        "reward_versions": [asdict(v) for v in memory.reward_versions[-PREVIOUS_REWARD_VERSIONS:]],
        "reward_version_count": len(memory.reward_versions),
        "previous_curriculum_analysis": previous.curriculum if previous else "",
        "previous_reward_analysis": previous.reward if previous else "",
        "active_reward_code": ctx.active_reward_code.strip(),
    }


UNUSABLE_REPLIES = frozenset({"malformed_response", "client_error"})  # provider failures that are not outages


def _call(responder: Responder, role: str, shared: dict, inputs: dict, ctx: PlanningContext, calls) -> str:
    """Render the role's template, ask the responder, keep the call; a provider failure pauses the round."""
    template = f"{role}.j2"
    prompt = render(template, **select(template, shared), **inputs)
    start = time.perf_counter()
    try:
        reply = responder.respond(role, prompt, ctx, inputs)
    except ProviderError as exc:
        calls.append(AgentCallRecord(role=role, prompt=prompt, reply=None, error=f"{exc.kind}: {exc.message}"))
        unusable = exc.kind in UNUSABLE_REPLIES  # it answered, but not in a form anyone can use
        what = "answered with something unusable" if unusable else "could not be reached"
        raise PlanningPaused(
            f"the {role.replace('_', ' ')} agent {what}: {exc.message.rstrip('. ')}. "
            "Nothing is lost; fix the cause and resume the run.",
            calls,
        ) from exc
    reply.latency_ms = reply.latency_ms or (time.perf_counter() - start) * 1000
    calls.append(AgentCallRecord(role=role, prompt=prompt, reply=reply))
    return reply.text


def check_reward_reply(text: str, scenario: str, dry_run: bool) -> RewardCandidate:
    """D_R: exactly one fenced python block, the static checks, then the dry run (when available).

    Raises RewardCodeError for anything the agent can fix; SandboxEnvironmentError is left to
    the caller (never blamed on the code).
    """
    code = extract_reward_code(text)
    if not dry_run:
        compile_reward(code)
        return RewardCandidate(index=0, code=code)
    report = check_reward(code, scenario)
    if not report.ok:
        raise RewardCodeError("; ".join(report.errors))
    ranges = {k: [float(x) for x in v] for k, v in report.component_ranges.items()}
    return RewardCandidate(index=0, code=code, warnings=list(report.warnings), component_ranges=ranges)


def _curriculum(responder, shared, feedback, analysis, ctx, calls) -> tuple[CurriculumChoice | None, str]:
    """The curriculum generation call, re-asked with the decoding error; (choice, "") or (None, last error)."""
    error = ""
    for _ in range(ctx.max_reasks + 1):
        inputs = {**feedback, "curriculum_analysis": analysis, "previous_error": error}
        text = _call(responder, "curriculum_generation", shared, inputs, ctx, calls)
        try:
            choice = decode_curriculum(text)
        except DecodeError as exc:
            error = f"curriculum: {exc}"
            calls[-1].error = error
            continue
        calls[-1].parsed = {
            "cell": choice.cell.key,
            "rationale": choice.rationale,
            "rehearse": choice.rehearsal.model_dump(mode="json"),
        }
        return choice, ""
    return None, error


def _reward_candidate(index, responder, shared, inputs, ctx, calls) -> RewardCandidate:
    error = ""
    for _ in range(ctx.max_reasks + 1):
        asked = {**inputs, "previous_error": error, "candidate": index}
        text = _call(responder, "reward_generation", shared, asked, ctx, calls)
        try:
            candidate = check_reward_reply(text, ctx.scenario, ctx.dry_run)
        except RewardCodeError as exc:
            error = f"reward: {exc}"
            calls[-1].error = error
            continue
        except SandboxEnvironmentError as exc:
            calls[-1].error = f"sandbox environment: {exc}"
            raise PlanningPaused(
                f"the reward sandbox itself failed (not the reward code's fault): {exc}. "
                "Nothing is lost; fix the cause and resume the run.",
                calls,
            ) from exc
        candidate.index = index
        calls[-1].parsed = {"code": candidate.code, "candidate": index, "warnings": candidate.warnings}
        return candidate
    return RewardCandidate(index=index, error=error)


def rank_candidates(candidates: list[RewardCandidate], cell: str, ranker: Ranker | None, calls) -> None:
    """Rank the valid candidates by their short evaluation's score (higher is better), in place.

    A candidate whose reward fails during the evaluation is marked failed; any other failure of
    the evaluation is the environment's and pauses the round.
    """
    valid = [c for c in candidates if not c.error]
    if len(valid) < 2 or ranker is None:
        return
    unique = list(dict.fromkeys(c.code for c in valid))  # identical programs are evaluated once
    try:
        by_code = dict(zip(unique, ranker(unique, cell), strict=True))
    except Exception as exc:
        raise PlanningPaused(
            f"the short evaluation ranking the reward candidates failed (not the reward code's fault): "
            f"{type(exc).__name__}: {exc}. Nothing is lost; fix the cause and resume the run.",
            calls,
        ) from exc
    for candidate in valid:
        candidate.evaluation = evaluation = dict(by_code[candidate.code])
        if evaluation.get("score") is None:
            candidate.error = f"reward: failed during the short evaluation: {evaluation.get('error', 'no score')}"
    ranked = sorted((c for c in valid if not c.error), key=lambda c: (-c.evaluation["score"], c.index))
    for rank, candidate in enumerate(ranked, start=1):
        candidate.rank = rank


def plan_proposal(ctx: PlanningContext, responder: Responder, ranker: Ranker | None = None) -> ProposalDraft:
    """Run one planning round and return a draft for the reviewer.

    Bad replies never raise (they end as a failed draft with the error); a provider failure or
    a broken sandbox raises PlanningPaused with the calls made so far.
    """
    calls: list[AgentCallRecord] = []
    shared = prompt_context(ctx)
    feedback = {
        "curriculum_feedback": render("curriculum_reflection.j2", **select("curriculum_reflection.j2", shared)).strip(),
        "reward_feedback": render("reward_reflection.j2", **select("reward_reflection.j2", shared)).strip(),
    }
    cur_analysis = ""
    if ctx.with_analysis:
        inputs = {"curriculum_feedback": feedback["curriculum_feedback"]}
        cur_analysis = _call(responder, "curriculum_analysis", shared, inputs, ctx, calls)
    cur_inputs = {"curriculum_feedback": feedback["curriculum_feedback"]}
    choice, error = _curriculum(responder, shared, cur_inputs, cur_analysis, ctx, calls)
    cell, rationale = (choice.cell.key, choice.rationale) if choice else ("", "")
    rehearsal = choice.rehearsal.model_dump(mode="json") if choice and choice.rehearsal.cells else {}

    if not ctx.reward_due:
        return ProposalDraft(
            cell=cell,
            rehearsal=rehearsal,
            curriculum_analysis=cur_analysis,
            curriculum_rationale=rationale,
            reward_analysis="",
            reward_code=ctx.active_reward_code,
            calls=calls,
            error=error,
        )
    rew_analysis = ""
    if ctx.with_analysis:
        inputs = {"reward_feedback": feedback["reward_feedback"], "cell": cell}
        rew_analysis = _call(responder, "reward_analysis", shared, inputs, ctx, calls)
    rew_inputs = {"reward_feedback": feedback["reward_feedback"], "reward_analysis": rew_analysis, "cell": cell}
    candidates = [_reward_candidate(i, responder, shared, rew_inputs, ctx, calls) for i in range(ctx.reward_candidates)]
    if cell:
        rank_candidates(candidates, cell, ranker, calls)
    valid = sorted((c for c in candidates if not c.error), key=lambda c: (c.rank or 0, c.index))
    reward_error = "" if valid else candidates[-1].error
    if valid and valid[0].code.strip() == ctx.active_reward_code.strip():
        if responder.is_llm:
            rew_analysis = f"{UNCHANGED}\n\n{rew_analysis}"  # the rule-based team says so itself
        elif len(valid) > 1 and valid[0].rank == 1:
            rew_analysis = f"{KEPT_BY_RANKING}\n\n{rew_analysis}"
    return ProposalDraft(
        cell=cell,
        rehearsal=rehearsal,
        curriculum_analysis=cur_analysis,
        curriculum_rationale=rationale,
        reward_analysis=rew_analysis,
        reward_code=valid[0].code if valid else "",
        calls=calls,
        error="; ".join(e for e in (error, reward_error) if e),
        candidates=candidates,
    )
