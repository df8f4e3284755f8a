"""The planning round of the paper's equations (10) and (11), shared by every agent team.

Reflectors turn memory into feedback; analysis agents (optional: the "w/o AP" ablation)
write key points; generation agents answer in a fixed format that is decoded and checked
here, with bounded re-asks on a decode or sandbox failure.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field
from typing import Protocol

from learningflow.agents.decoding import DecodeError, decode_curriculum
from learningflow.agents.memory import Memory
from learningflow.agents.prompts import render
from learningflow.sim.curriculum import DENSITIES, MOTION_MODES, all_cell_keys
from learningflow.sim.reward_state import accessible_variables_listing
from learningflow.sim.scenarios import get_scenario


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
    max_reasks: int = 2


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
class ProposalDraft:
    cell: str
    curriculum_analysis: str
    curriculum_rationale: str
    reward_analysis: str
    reward_code: str
    calls: list[AgentCallRecord]
    error: str = ""


class Responder(Protocol):
    """Answers one role's prompt: an LLM provider adapter or the offline rule-based team."""

    label: str
    is_llm: bool

    def respond(self, role: str, prompt: str, ctx: PlanningContext, inputs: dict) -> AgentReply: ...


def prompt_context(ctx: PlanningContext) -> dict:
    """The template variables every role shares (switching scenario changes only its description)."""
    spec = get_scenario(ctx.scenario)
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
        "stages": [asdict(s) for s in ctx.memory.stages],
        "reviewer_notes": [asdict(n) for n in ctx.memory.feedback],
        "active_reward_code": ctx.active_reward_code.strip(),
    }


def _call(responder: Responder, role: str, template: str, ctx: PlanningContext, inputs: dict, calls) -> str:
    prompt = render(template, **prompt_context(ctx), **inputs)
    start = time.perf_counter()
    reply = responder.respond(role, prompt, ctx, inputs)
    reply.latency_ms = reply.latency_ms or (time.perf_counter() - start) * 1000
    calls.append(AgentCallRecord(role=role, prompt=prompt, reply=reply))
    return reply.text


def plan_proposal(ctx: PlanningContext, responder: Responder) -> ProposalDraft:
    """Run one planning round and return a draft for the reviewer (never raises on bad replies)."""
    from learningflow.agents.sandbox import RewardCodeError, compile_reward, extract_reward_code

    calls: list[AgentCallRecord] = []
    base = prompt_context(ctx)
    feedback = {
        "curriculum_feedback": render("curriculum_reflection.j2", **base).strip(),
        "reward_feedback": render("reward_reflection.j2", **base).strip(),
    }
    cur_analysis = ""
    if ctx.with_analysis:
        cur_analysis = _call(responder, "curriculum_analysis", "curriculum_analysis.j2", ctx, feedback, calls)
    cell, rationale, error = "", "", ""
    for _ in range(ctx.max_reasks + 1):
        text = _call(
            responder,
            "curriculum_generation",
            "curriculum_generation.j2",
            ctx,
            {**feedback, "curriculum_analysis": cur_analysis},
            calls,
        )
        try:
            decoded, rationale = decode_curriculum(text)
            cell, error = decoded.key, ""
            calls[-1].parsed = {"cell": cell, "rationale": rationale}
            break
        except DecodeError as exc:
            error = f"curriculum: {exc}"
            calls[-1].error = error

    rew_analysis = ""
    if ctx.with_analysis:
        rew_analysis = _call(responder, "reward_analysis", "reward_analysis.j2", ctx, {**feedback, "cell": cell}, calls)
    code, reward_error = "", ""
    for _ in range(ctx.max_reasks + 1):
        text = _call(
            responder,
            "reward_generation",
            "reward_generation.j2",
            ctx,
            {**feedback, "reward_analysis": rew_analysis, "previous_error": reward_error},
            calls,
        )
        try:
            code = extract_reward_code(text)
            compile_reward(code)
            calls[-1].parsed = {"code": code}
            reward_error = ""
            break
        except RewardCodeError as exc:
            reward_error = f"reward: {exc}"
            calls[-1].error = reward_error
    return ProposalDraft(
        cell=cell,
        curriculum_analysis=cur_analysis,
        curriculum_rationale=rationale,
        reward_analysis=rew_analysis,
        reward_code=code,
        calls=calls,
        error="; ".join(e for e in (error, reward_error) if e),
    )
