"""Run memory as plain data: what happened per stage, reward versions, reviewer feedback."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from learningflow.sim.outcomes import OUTCOMES


@dataclass(frozen=True)
class Stat:
    """min / mean / max of a series and its trend (least-squares slope per 100 episodes)."""

    min: float
    mean: float
    max: float
    trend: float

    @classmethod
    def of(cls, values: Sequence[float]) -> Stat:
        a = np.asarray(values, dtype=float)
        if a.size == 0:
            return cls(0.0, 0.0, 0.0, 0.0)
        slope = float(np.polyfit(np.arange(a.size), a, 1)[0]) * 100 if a.size > 1 else 0.0
        return cls(float(a.min()), float(a.mean()), float(a.max()), slope)


@dataclass(frozen=True)
class StageSummary:
    """One finished stage: its cell, outcome rates, return and per-component statistics."""

    index: int
    cell: str
    episodes: int
    rates: dict[str, float]  # outcome -> fraction of episodes
    rates_by_cell: dict[str, dict[str, float]]  # cell actually played (eps picks) -> rates
    ret: Stat
    components: dict[str, Stat]
    reward_code_hash: str = ""
    # Eureka-style feedback: Pearson correlation of each component's episode sum with success (None: constant)
    success_correlation: dict[str, float | None] = field(default_factory=dict)
    episodes_by_cell: dict[str, int] = field(default_factory=dict)  # cell actually played -> episodes


@dataclass(frozen=True)
class ReviewerNote:
    """A person's decision on an earlier proposal, fed into the next round's prompt."""

    reviewer: str
    action: str  # approve / edit_approve / reject / replan
    comment: str
    stage_index: int
    edited: bool = False
    edit_diff: str = ""  # unified diff proposed -> what the reviewer approved, when edited
    proposed_cell: str = ""
    chosen_cell: str = ""  # the cell the reviewer trained instead of the proposed one ("" = as proposed)
    eps: float | None = None  # the stage's eps the reviewer set (None = the schedule's)
    next_cell: str = ""  # structured feedback: a cell, or easier / harder / same ("" = none)
    components: dict[str, str] = field(default_factory=dict)  # structured feedback: component -> raise/lower/keep

    @property
    def structured(self) -> list[str]:
        """The structured part as plain lines, for the prompts and the rationales that quote it."""
        lines = [f"trained {self.chosen_cell} instead of the proposed {self.proposed_cell}"] if self.chosen_cell else []
        if self.eps is not None:
            lines.append(f"set the stage's eps to {self.eps:g}")
        if self.next_cell:
            lines.append(f"next cell: {self.next_cell}")
        lines += [f"{direction} the {name} component" for name, direction in self.components.items()]
        return lines


@dataclass(frozen=True)
class PreferenceNote:
    """A reviewer preferred one recorded episode to another: each described as 'stage 3, low/normal, seed 0,
    success' (or 'reward candidate 1 of proposal 7, ...'), with the tags and comment given."""

    reviewer: str
    better: str
    worse: str
    tags: tuple[str, ...] = ()
    comment: str = ""


@dataclass(frozen=True)
class RewardVersion:
    """The reward code a stage trained under, and who wrote its final form."""

    stage_index: int
    code: str
    code_hash: str
    author: str  # the agent team's label, or the reviewer who edited it


@dataclass(frozen=True)
class Analysis:
    """The analysis agents' texts of one earlier proposal (A_n of the paper's eqs. 10 and 11)."""

    stage_index: int
    curriculum: str
    reward: str


@dataclass
class Memory:
    """Everything the reflectors and agents may know about a run so far."""

    scenario: str
    stages: list[StageSummary] = field(default_factory=list)
    reward_versions: list[RewardVersion] = field(default_factory=list)
    feedback: list[ReviewerNote] = field(default_factory=list)
    analyses: list[Analysis] = field(default_factory=list)  # earlier analysis texts, oldest first
    preferences: list[PreferenceNote] = field(default_factory=list)  # a reviewer's episode comparisons, oldest first

    @property
    def preference_tags(self) -> dict[str, int]:
        """How often the reviewer gave each tag to a comparison: which behaviours matter to them, most used first."""
        counts: dict[str, int] = {}
        for note in self.preferences:
            for tag in note.tags:
                counts[tag] = counts.get(tag, 0) + 1
        return dict(sorted(counts.items(), key=lambda kv: (-kv[1], kv[0])))

    @property
    def cell_history(self) -> list[str]:
        return [s.cell for s in self.stages]

    @property
    def last(self) -> StageSummary | None:
        return self.stages[-1] if self.stages else None

    @property
    def last_analysis(self) -> Analysis | None:
        return self.analyses[-1] if self.analyses else None


def summarize_stage(index: int, cell: str, episodes: Sequence[dict], code_hash: str = "") -> StageSummary:
    """Aggregate episode records ({outcome, ret, components, cell}) of one stage."""
    n = len(episodes)
    rates = {o: (sum(e["outcome"] == o for e in episodes) / n if n else 0.0) for o in OUTCOMES}
    by_cell: dict[str, dict[str, float]] = {}
    counts: dict[str, int] = {}
    for c in sorted({e["cell"] for e in episodes}):
        sub = [e for e in episodes if e["cell"] == c]
        by_cell[c] = {o: sum(e["outcome"] == o for e in sub) / len(sub) for o in OUTCOMES}
        counts[c] = len(sub)
    names = sorted({k for e in episodes for k in e["components"]})
    components = {k: Stat.of([e["components"].get(k, 0.0) for e in episodes]) for k in names}
    success = [e["outcome"] == "success" for e in episodes]
    correlation = {k: correlation_with(success, [e["components"].get(k, 0.0) for e in episodes]) for k in names}
    return StageSummary(
        index=index,
        cell=cell,
        episodes=n,
        rates=rates,
        rates_by_cell=by_cell,
        ret=Stat.of([e["ret"] for e in episodes]),
        components=components,
        reward_code_hash=code_hash,
        success_correlation=correlation,
        episodes_by_cell=counts,
    )


def correlation_with(flags: Sequence[bool], values: Sequence[float]) -> float | None:
    """Pearson correlation of per-episode values with a 0/1 outcome (the point-biserial correlation); None
    when either side is constant (no episode succeeded, or the term never changed), where it is undefined."""
    x, y = np.asarray(values, dtype=float), np.asarray(flags, dtype=float)
    if x.size < 2 or np.ptp(x) == 0 or np.ptp(y) == 0:
        return None
    return float(np.corrcoef(x, y)[0, 1])
