"""The offline rule-based agent team ("no LLM"): deterministic answers from the same memory.

It replies in exactly the formats an LLM must produce, so its output goes through the same
decoding and sandbox as any model's.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from learningflow.agents.coefficients import read_coefficients, render_reply
from learningflow.agents.curriculum_rules import (
    PROGRESSION,
    CurriculumPlan,
    ever_mastered,
    evidence,
    plan_curriculum,
    position,
    rehearsal_for,
)
from learningflow.agents.memory import Memory, RewardVersion, StageSummary
from learningflow.agents.prompts import render
from learningflow.agents.steering import Steering, latest_feedback
from learningflow.agents.team import AgentReply, PlanningContext
from learningflow.reward import code_hash
from learningflow.sim.scenarios import get_scenario

BASE_COEFFICIENTS = {
    "progress": 0.02,  # per metre gained
    "speed": 0.1,  # per step at the speed limit
    "headway": 0.1,  # per step below the headway threshold
    "headway_s": 1.0,  # s, headway threshold
    "lane_change": 0.05,
    "success": 10.0,
    "collision": 10.0,
    "timeout": 5.0,
}


SHAPING_TERMS = ("progress", "speed", "headway", "lane_change")  # per-step terms (the terminal ones are outcomes)
PENALTY_TERMS = ("headway", "lane_change")  # shaping terms that subtract
ANTI_CORRELATION = 0.3  # a shaping term whose episode sum correlates with success at or below -this is lowered
CORRELATION_FLOOR = 0.25  # ... once per revision, never below this share of the manual reward's weight
STEP = 1.5  # factor of one adjustment of a weight, automatic or asked for by a reviewer
AUTO_CAPS = {"collision": 30.0, "headway": 0.3, "progress": 0.1, "timeout": 20.0}  # automatic raises stop here
# timeout / collision penalty once collisions dominate traffic: the manual reward's ratio
TIMEOUT_SHARE = BASE_COEFFICIENTS["timeout"] / BASE_COEFFICIENTS["collision"]


def requested_cell(memory: Memory, request: str) -> str:
    """The cell a reviewer asked for: a cell key, or easier / harder / same than the last trained cell."""
    last = memory.last.cell if memory.last else PROGRESSION[0]
    pos = position(last)
    easier = [c for c in PROGRESSION if position(c) < pos] or PROGRESSION[:1]
    harder = [c for c in PROGRESSION if position(c) > pos] or PROGRESSION[-1:]
    steps = {"easier": easier[-1], "harder": harder[0]}
    return steps.get(request, last if request == "same" else request)


@dataclass
class RewardPlan:
    """The next reward's weights and what the round did, each line true of the code it returns."""

    coefficients: dict[str, float] | None  # None: the active program is kept as it is
    unchanged: bool
    findings: list[str] = field(default_factory=list)
    not_acted: list[str] = field(default_factory=list)


def reward_plan(memory: Memory, scenario: str, active_code: str, steering: Steering) -> RewardPlan:
    """The next weights from the active ones: the stages trained under the active reward adjust them (unless the
    reviewer wrote it, or said "keep" for a term), the reviewer's raise / lower moves them; unchanged if none."""
    edit = reviewer_edit(memory)
    current = read_coefficients(active_code, scenario)
    if current is None and edit is not None:  # hand-written code the team cannot rewrite
        asked = [f"{d} {name}" for name, d in steering.components.items() if d != "keep"]
        reason = (
            f"the active reward was written by {edit.author} and does not follow the rule-based template, so the "
            "team cannot change its weights; edit the code instead"
        )
        not_acted = [f"{', '.join(asked)}: {reason}"] if asked else []
        kept = f"The active reward was edited by {edit.author}; it is kept as it is."
        return RewardPlan(None, True, [kept], not_acted)
    findings, not_acted = [], []
    if current is None:  # another team's program: start again from the manual reward's weights
        current = dict(BASE_COEFFICIENTS)
        findings.append("The active reward does not follow the rule-based template; the manual reward's weights apply.")
    if edit is not None:
        findings.append(f"The active reward was edited by {edit.author}; the team changes only what a reviewer asks.")
    c = dict(current)
    keep = {name for name, d in steering.components.items() if d == "keep"}
    digest = code_hash(active_code)
    under_active = [] if edit else [s for s in memory.stages if s.reward_code_hash == digest]
    for s in under_active:
        findings += _adjust_from(s, c, keep)
    if under_active:  # once per revision, from the latest stage: the correlations of the policy as it is now
        findings += _follow_correlations(under_active[-1], c, keep)
    if edit is None and "timeout" not in keep:
        findings += _price_waiting(under_active, c)
    for name, direction in steering.components.items():
        if direction == "keep":
            findings.append(f"Reviewer asked to keep {name}: its weight stays {c.get(name, 0):g}.")
        elif name not in c:
            not_acted.append(f"{direction} {name}: the rule-based reward has no {name} term")
        else:
            before = c[name]
            c[name] = before * STEP if direction == "raise" else before / STEP
            findings.append(f"Reviewer asked to {direction} {name}: {before:g} -> {c[name]:.4g}.")
    # The paper's failure case: accumulated shaping must stay below the terminal success reward.
    shaping = shaping_bound(c, scenario)
    if shaping >= c["success"] and "success" not in keep:
        c["success"] = round(shaping * 1.5, 2)
        findings.append(f"Success reward raised to {c['success']} to dominate accumulated shaping.")
    c = {k: round(v, 4) for k, v in c.items()}
    return RewardPlan(c, c == current, findings, not_acted)


def _adjust_from(s: StageSummary, c: dict[str, float], keep: set[str]) -> list[str]:
    """The automatic adjustments one stage's outcome and component statistics ask for (terms to keep skipped)."""
    findings = []

    def bump(name: str, factor: float) -> None:
        if name not in keep:
            c[name] = min(c[name] * factor, AUTO_CAPS.get(name, float("inf"))) if factor > 1 else c[name] * factor

    rates = s.rates
    if rates["collision"] > 0.3:
        bump("collision", STEP)
        bump("headway", STEP)
        findings.append(
            f"Stage {s.index}: collisions at {100 * rates['collision']:.0f}%: collision penalty "
            f"{c['collision']:.2f}, headway penalty {c['headway']:.3f}."
        )
    if rates["timeout"] > 0.3:
        bump("progress", STEP)
        bump("timeout", STEP)
        findings.append(
            f"Stage {s.index}: timeouts at {100 * rates['timeout']:.0f}%: progress weight {c['progress']:.3f}, "
            f"timeout penalty {c['timeout']:.2f}."
        )
    lane = s.components.get("lane_change")
    if lane is not None and lane.mean < -0.5:
        bump("lane_change", 0.5)
        findings.append(
            f"Stage {s.index}: lane-change penalty dominates (mean {lane.mean:.2f}): now {c['lane_change']:.3f}."
        )
    return findings


def _follow_correlations(s: StageSummary, c: dict[str, float], keep: set[str]) -> list[str]:
    """Lower (by STEP, not below CORRELATION_FLOOR x the manual weight) each shaping term whose episode sum
    correlates with success at or below -ANTI_CORRELATION: it works against the task."""
    findings = []
    for name in SHAPING_TERMS:
        r = s.success_correlation.get(name)
        if r is None or r > -ANTI_CORRELATION or name not in c or name in keep:
            continue
        before, floor = c[name], CORRELATION_FLOOR * BASE_COEFFICIENTS[name]
        c[name] = max(before / STEP, floor)
        if c[name] == before:
            continue
        why = (
            "the penalty falls mostly on episodes that succeed"
            if name in PENALTY_TERMS
            else "the term pays most in episodes that fail"
        )
        findings.append(
            f"Stage {s.index}: the {name} term's episode sum correlates with success at {r:+.2f} "
            f"(<= -{ANTI_CORRELATION:g}): {why}, so it works against the task: weight {before:.4g} -> {c[name]:.4g}."
        )
    return findings


def _price_waiting(stages: list[StageSummary], c: dict[str, float]) -> list[str]:
    """Set the timeout penalty by the failure that dominates the traffic cells' episodes under the active reward:
    as high as the collision penalty while timeouts dominate or nothing is measured yet (a cheaper timeout teaches
    the policy to wait in dense traffic instead of merging or overtaking), TIMEOUT_SHARE of it once collisions
    dominate (a timeout as dear as a crash then pushes the policy into gaps it cannot take)."""
    traffic = [e for cell, e in evidence(stages, len(stages)).items() if not cell.startswith("empty/")]
    sums = {outcome: sum(getattr(e, outcome) * e.episodes for e in traffic) for outcome in ("collision", "timeout")}
    before = c["timeout"]
    parity = "a timeout costs as much as a collision, so waiting is not the cheaper failure in dense traffic"
    if sums["collision"] > sums["timeout"]:
        c["timeout"] = round(c["collision"] * TIMEOUT_SHARE, 4)
        why = (
            f"collisions dominate the traffic cells' episodes under the active reward ({sums['collision']:.0f} "
            f"against {sums['timeout']:.0f} timeouts): a timeout costs {100 * TIMEOUT_SHARE:.0f}% of a collision, "
            "so the policy is not pushed into gaps it cannot take"
        )
    elif traffic:
        c["timeout"] = max(c["timeout"], c["collision"])
        why = (
            f"timeouts dominate the traffic cells' episodes under the active reward ({sums['timeout']:.0f} against "
            f"{sums['collision']:.0f} collisions): {parity}"
        )
    else:
        c["timeout"] = max(c["timeout"], c["collision"])
        why = f"no episode with traffic has said yet which failure dominates: {parity}"
    if c["timeout"] == before:
        return []
    return [f"Timeout penalty {before:g} -> {c['timeout']:.4g}: {why}."]


def shaping_bound(c: dict[str, float], scenario: str) -> float:
    """Largest per-episode sum of positive shaping: the whole route's progress plus full speed every step."""
    spec = get_scenario(scenario)
    return c["progress"] * spec.route_length + c["speed"] * spec.max_steps


def reviewer_edit(memory: Memory) -> RewardVersion | None:
    """The active reward when a reviewer wrote its final form (the rule-based team then keeps it)."""
    last = memory.reward_versions[-1] if memory.reward_versions else None
    return last if last is not None and last.author.startswith("reviewer ") else None


def feedback_lines(steering: Steering, cell: str | None) -> tuple[list[str], list[str]]:
    """What this round took from the reviewer's latest feedback and what it did not act on (and why)."""
    note = steering.note
    if note is None:
        return [], []
    acted, not_acted = [], []
    if steering.cell_request and cell is not None:
        asked = steering.cell_request
        shown = asked if asked == cell else f"{asked} ({cell})"
        acted.append(f"next cell {shown}, from {steering.cell_source}")
    if steering.free_text_only:
        not_acted.append(
            f'the comment "{note.comment.strip()}" names no cell and the form was empty; free text is read only '
            "by an LLM team"
        )
    return acted, not_acted


class OfflineTeam:
    """Fills every role deterministically; labelled "no LLM" wherever it is shown."""

    label = "Rule-based team (no LLM)"
    is_llm = False

    def respond(self, role: str, prompt: str, ctx: PlanningContext, inputs: dict) -> AgentReply:
        text = getattr(self, f"_{role}")(ctx, inputs)
        return AgentReply(text=text.strip(), provider="offline", model="rule-based (no LLM)")

    def _curriculum(self, ctx: PlanningContext) -> tuple[CurriculumPlan, Steering]:
        steering = latest_feedback(ctx.memory, ctx.stage_index)
        if steering.cell_request:
            cell = requested_cell(ctx.memory, steering.cell_request)
            rehearsal, words = rehearsal_for(cell, ever_mastered(ctx.memory.stages), evidence(ctx.memory.stages))
            quoted = f' ("{steering.note.comment.strip()}")' if steering.cell_source == "the comment" else ""
            asked = (
                f"Reviewer {steering.note.reviewer} asked for {steering.cell_request} in {steering.cell_source}"
                f"{quoted}; this stage trains {cell}."
            )
            return CurriculumPlan("reviewer", cell, rehearsal, [asked, words]), steering
        return plan_curriculum(ctx.memory), steering

    def _curriculum_analysis(self, ctx: PlanningContext, inputs: dict) -> str:
        plan, steering = self._curriculum(ctx)
        acted, not_acted = feedback_lines(steering, plan.cell)
        return render(
            "offline/curriculum_analysis.md.j2",
            last=ctx.memory.last,
            plan=plan,
            reviewer=steering.note.reviewer if steering.note else "",
            acted=acted,
            not_acted=not_acted,
        )

    def _curriculum_generation(self, ctx: PlanningContext, inputs: dict) -> str:
        plan, _ = self._curriculum(ctx)
        rehearse = plan.rehearsal.model_dump(mode="json") if plan.rehearsal.cells else None
        return render(
            "offline/curriculum_generation.json.j2", cell=plan.cell, rationale=" ".join(plan.lines), rehearse=rehearse
        )

    def _plan(self, ctx: PlanningContext) -> tuple[RewardPlan, Steering]:
        steering = latest_feedback(ctx.memory, ctx.stage_index)
        return reward_plan(ctx.memory, ctx.scenario, ctx.active_reward_code, steering), steering

    def _reward_analysis(self, ctx: PlanningContext, inputs: dict) -> str:
        plan, steering = self._plan(ctx)
        acted = [f"{d} {n}" for n, d in steering.components.items() if n in (plan.coefficients or {})]
        return render(
            "offline/reward_analysis.md.j2",
            last=ctx.memory.last,
            plan=plan,
            shaping_bound=shaping_bound(plan.coefficients, ctx.scenario) if plan.coefficients else None,
            max_steps=get_scenario(ctx.scenario).max_steps,
            reviewer=steering.note.reviewer if steering.note else "",
            acted=acted if plan.coefficients else [],
            not_acted=plan.not_acted + feedback_lines(steering, None)[1],
            checked=ctx.reward_candidates >= 2 and not plan.unchanged,
        )

    def _reward_generation(self, ctx: PlanningContext, inputs: dict) -> str:
        """Candidate 0 (and every even one) is the plan's reward; with K >= 2 every odd candidate keeps the active
        reward, so the short evaluation decides whether the revision replaces it."""
        plan, _ = self._plan(ctx)
        if plan.unchanged or inputs.get("candidate", 0) % 2 == 1:
            return render("offline/reward_kept.md.j2", code=ctx.active_reward_code.strip())
        return render_reply(plan.coefficients, ctx.scenario)
