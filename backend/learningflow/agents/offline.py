"""The offline rule-based agent team ("no LLM"): deterministic answers from the same memory.

It replies in exactly the formats an LLM must produce, so its output goes through the same
decoding and sandbox as any model's.
"""

from __future__ import annotations

from dataclasses import asdict

from learningflow.agents.memory import Memory, RewardVersion
from learningflow.agents.prompts import render
from learningflow.agents.team import AgentReply, PlanningContext
from learningflow.sim.scenarios import get_scenario

ADVANCE_AT = 0.8  # success rate at which a cell counts as mastered
STEP_BACK_AT = 0.3  # success rate below which (with collisions dominating) we step back

# Easy-to-hard path through the curriculum set: density first, then motion modes.
PROGRESSION = [
    "empty/normal",
    "low/defensive",
    "low/normal",
    "low/random",
    "medium/normal",
    "medium/random",
    "high/normal",
    "high/aggressive",
    "high/random",
]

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


def curriculum_verdict(memory: Memory) -> tuple[str, str]:
    """advance / hold / step_back from the last stage's success and collision rates, and the next cell."""
    last = memory.last
    if last is None:
        return "start", PROGRESSION[0]
    pos = PROGRESSION.index(last.cell) if last.cell in PROGRESSION else 0
    rates = last.rates
    if rates["success"] >= ADVANCE_AT:
        return "advance", PROGRESSION[min(pos + 1, len(PROGRESSION) - 1)]
    if rates["success"] < STEP_BACK_AT and rates["collision"] >= rates["timeout"] and pos > 0:
        return "step_back", PROGRESSION[pos - 1]
    return "hold", last.cell


def reward_coefficients(memory: Memory, scenario: str) -> tuple[dict[str, float], list[str]]:
    """Adjust the manual reward's weights stage by stage from the outcome and component statistics."""
    c = dict(BASE_COEFFICIENTS)
    findings: list[str] = []
    for s in memory.stages:
        if s.rates["collision"] > 0.3:
            c["collision"] = min(c["collision"] * 1.5, 30.0)
            c["headway"] = min(c["headway"] * 1.5, 0.3)
            findings.append(
                f"Stage {s.index}: collisions at {100 * s.rates['collision']:.0f}%: collision penalty raised "
                f"to {c['collision']:.2f}, headway penalty to {c['headway']:.3f}."
            )
        if s.rates["timeout"] > 0.3:
            c["progress"] = min(c["progress"] * 1.5, 0.1)
            c["timeout"] = min(c["timeout"] * 1.5, 20.0)
            findings.append(
                f"Stage {s.index}: timeouts at {100 * s.rates['timeout']:.0f}%: progress weight raised to "
                f"{c['progress']:.3f}, timeout penalty to {c['timeout']:.2f}."
            )
        lane = s.components.get("lane_change")
        if lane is not None and lane.mean < -0.5:
            c["lane_change"] = max(c["lane_change"] * 0.5, 0.01)
            findings.append(f"Stage {s.index}: lane-change penalty dominates (mean {lane.mean:.2f}); halved.")
    if memory.stages and not findings:
        findings.append("Outcome rates are healthy; the coefficients are kept.")
    # The paper's failure case: accumulated shaping must stay below the terminal success reward.
    shaping = shaping_bound(c, scenario)
    if shaping >= c["success"]:
        c["success"] = round(shaping * 1.5, 2)
        findings.append(f"Success reward raised to {c['success']} to dominate accumulated shaping.")
    return {k: round(v, 4) for k, v in c.items()}, findings


def shaping_bound(c: dict[str, float], scenario: str) -> float:
    """Largest per-episode sum of positive shaping: the whole route's progress plus full speed every step."""
    spec = get_scenario(scenario)
    return c["progress"] * spec.route_length + c["speed"] * spec.max_steps


def reviewer_edit(memory: Memory) -> RewardVersion | None:
    """The active reward when a reviewer wrote its final form (the rule-based team then keeps it)."""
    last = memory.reward_versions[-1] if memory.reward_versions else None
    return last if last is not None and last.author.startswith("reviewer ") else None


class OfflineTeam:
    """Fills every role deterministically; labelled "no LLM" wherever it is shown."""

    label = "Rule-based team (no LLM)"
    is_llm = False

    def respond(self, role: str, prompt: str, ctx: PlanningContext, inputs: dict) -> AgentReply:
        text = getattr(self, f"_{role}")(ctx)
        return AgentReply(text=text.strip(), provider="offline", model="rule-based (no LLM)")

    def _notes(self, ctx: PlanningContext) -> list[dict]:
        return [asdict(n) for n in ctx.memory.feedback if n.comment]

    def _curriculum_analysis(self, ctx: PlanningContext) -> str:
        verdict, _ = curriculum_verdict(ctx.memory)
        return render(
            "offline/curriculum_analysis.md.j2",
            last=ctx.memory.last,
            verdict=verdict,
            advance_at=ADVANCE_AT,
            step_back_at=STEP_BACK_AT,
            reviewer_notes=self._notes(ctx),
        )

    def _curriculum_generation(self, ctx: PlanningContext) -> str:
        verdict, cell = curriculum_verdict(ctx.memory)
        reasons = {
            "start": "Start in the easiest cell so the policy first learns to reach the goal.",
            "advance": "The current cell is mastered; advance one step along the easy-to-hard path.",
            "hold": "The policy is still improving on this cell; hold it for another stage.",
            "step_back": "Collisions dominate; step back to an easier cell to consolidate.",
        }
        return render("offline/curriculum_generation.json.j2", cell=cell, rationale=reasons[verdict])

    def _reward_analysis(self, ctx: PlanningContext) -> str:
        max_steps = get_scenario(ctx.scenario).max_steps
        coefficients, findings = reward_coefficients(ctx.memory, ctx.scenario)
        return render(
            "offline/reward_analysis.md.j2",
            last=ctx.memory.last,
            findings=findings,
            coefficients=coefficients,
            shaping_bound=shaping_bound(coefficients, ctx.scenario),
            max_steps=max_steps,
            reviewer_notes=self._notes(ctx),
            kept_edit=edit.author if (edit := reviewer_edit(ctx.memory)) else "",
        )

    def _reward_generation(self, ctx: PlanningContext) -> str:
        if edit := reviewer_edit(ctx.memory):
            return render("offline/reward_kept.md.j2", author=edit.author, code=edit.code.strip())
        coefficients, _ = reward_coefficients(ctx.memory, ctx.scenario)
        return render("offline/reward_generation.md.j2", coefficients=coefficients, scenario=ctx.scenario)
