"""The rule-based team's curriculum: which cell a stage trains and what it rehearses, from the run's memory.

Every rule is stated with its numbers in `CurriculumPlan.lines`, which the analysis shows word for word:
- evidence per cell pools the episodes played on it (approved, rehearsed or eps-picked) in the last WINDOW stages,
  so one lucky or unlucky stage decides nothing alone;
- a cell is mastered when the Wilson lower bound of its success rate (one-sided 90%) reaches MASTERED_AT, on the
  window or on the last stage alone (a policy that just got better is not held back by its older episodes), so a
  rate from few episodes needs to be higher than one from many;
- advance to the first cell further along the path that is not mastered (cells the rehearsal already proved are
  skipped); once the last cell has been mastered, train the weakest target-mix cell, re-picked every stage;
- step back when success is below STEP_BACK_AT with collisions dominating, when collisions on the cell rose by
  COLLISION_RISE or more since the previous stage on it, or when they stayed above PERSISTENT_COLLISION on each of
  its last WINDOW stages (more of the cell is not teaching the policy to avoid traffic; the cell before, where it
  crashes less, can), but never twice in a row (no sliding down the path; whether the last stage was a step back
  is the rules' own verdict, replayed from the memory, so a review pick of an easier cell is not one);
- move on after PLATEAU_STAGES stages on one cell that gained less than PLATEAU_GAIN success: more of the same
  cell is not helping, and the budget is better spent further along (collisions persisting step back instead);
- rehearse REHEARSAL_SHARE of the non-eps episodes on the target mix and the cells mastered most recently, so the
  final task is seen from the start and what was learnt is not forgotten; each rehearsed cell is weighted by what
  is left to learn on it (1 - its success lower bound on the window, at least REHEARSAL_FLOOR; unplayed: 1), so
  the rehearsal goes where the target task is weakest and a cell that slips gets its weight back.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from learningflow.agents.memory import Memory, StageSummary
from learningflow.rl.curriculum import Rehearsal, target_mix

WINDOW = 3  # stages whose episodes count as evidence on a cell
Z = 1.2816  # one-sided 90% normal quantile of the Wilson bound
MASTERED_AT = 0.75  # Wilson lower bound of success at which a cell counts as mastered
MIN_EPISODES = 20  # ... on at least this many episodes (a handful of eps picks proves nothing)
STEP_BACK_AT = 0.3  # success below which (collisions dominating) the policy steps back
COLLISION_RISE = 0.10  # collision-rate rise on the same cell, stage to stage, that steps back
PERSISTENT_COLLISION = 0.3  # collision rate which, exceeded on each of a cell's last WINDOW stages, steps back
PLATEAU_STAGES = 3  # stages held on one cell after which a plateau moves on
PLATEAU_GAIN = 0.05  # success gain over those stages below which the cell has plateaued
REHEARSAL_SHARE = 0.5  # share of the non-eps episodes replaying the rehearsal cells (the most Rehearsal allows)
RECENT_MASTERED = 2  # mastered path cells rehearsed beside the target mix
REHEARSAL_FLOOR = 0.1  # least weight of a rehearsed cell (a mastered cell is still replayed, against forgetting)

# Easy-to-hard path: the empty road with normal drivers, then the target mix's cells by density (the final task's
# own cells, so the path itself trains the target task and reaches high density after three cells, not six).
PROGRESSION = [
    "empty/normal",
    "low/random",
    "medium/random",
    "high/random",
]
TARGET_MIX = [c.key for c in target_mix()]


def wilson_lower(successes: float, n: int, z: float = Z) -> float:
    """Lower Wilson score bound of a success rate (0 without episodes): stays honest for small n and rates near 1."""
    if n <= 0:
        return 0.0
    p = successes / n
    centre = p + z * z / (2 * n)
    spread = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return max(0.0, (centre - spread) / (1 + z * z / n))


@dataclass(frozen=True)
class CellEvidence:
    """Pooled outcomes of one cell over the window."""

    cell: str
    episodes: int
    success: float  # rate
    collision: float
    timeout: float

    @property
    def lower(self) -> float:
        return wilson_lower(self.success * self.episodes, self.episodes)

    @property
    def mastered(self) -> bool:
        return self.episodes >= MIN_EPISODES and self.lower >= MASTERED_AT

    def words(self) -> str:
        return (
            f"{self.cell}: success {100 * self.success:.0f}% of {self.episodes} episodes "
            f"(lower bound {100 * self.lower:.0f}%), collision {100 * self.collision:.0f}%"
        )


def _counts(stage: StageSummary) -> dict[str, int]:
    """Episodes per cell of a stage (summaries written before the counts were kept: all on the approved cell)."""
    return stage.episodes_by_cell or {stage.cell: stage.episodes}


def evidence(stages: list[StageSummary], window: int = WINDOW) -> dict[str, CellEvidence]:
    """Every cell played in the last `window` stages, with its episodes pooled."""
    sums: dict[str, list[float]] = {}
    for stage in stages[-window:]:
        for cell, n in _counts(stage).items():
            rates = stage.rates_by_cell.get(cell, stage.rates)
            acc = sums.setdefault(cell, [0, 0.0, 0.0, 0.0])
            acc[0] += n
            for i, outcome in enumerate(("success", "collision", "timeout"), start=1):
                acc[i] += rates.get(outcome, 0.0) * n
    return {cell: CellEvidence(cell, int(n), s / n, c / n, t / n) for cell, (n, s, c, t) in sums.items() if n > 0}


def position(cell: str) -> float:
    """A cell's place on the path; a cell off the path (a reviewer's choice) sits just before its density's first
    path cell, so mastering it leads to that cell and proves nothing about the others."""
    if cell in PROGRESSION:
        return PROGRESSION.index(cell)
    density = cell.split("/")[0]
    first = next((i for i, c in enumerate(PROGRESSION) if c.startswith(density + "/")), 0)
    return first - 0.5


@dataclass
class CurriculumPlan:
    """The verdict, the stage's cell and rehearsal, and each rule that led there in words."""

    verdict: str  # start / advance / hold / step_back / review
    cell: str
    rehearsal: Rehearsal
    lines: list[str] = field(default_factory=list)


def mastered_cells(stages: list[StageSummary]) -> set[str]:
    """Cells mastered on the window, or on the last stage alone."""
    return {c for window in (WINDOW, 1) for c, e in evidence(stages, window).items() if e.mastered}


def ever_mastered(stages: list[StageSummary]) -> list[str]:
    """Path cells that were mastered at some point (judged after each stage), in path order."""
    seen = set().union(*(mastered_cells(stages[:i]) for i in range(1, len(stages) + 1)))
    return [c for c in PROGRESSION if c in seen]


def rehearsal_weight(cell: str, ev: dict[str, CellEvidence]) -> float:
    """What is left to learn on a cell: 1 - its success lower bound on the window (unplayed: 1), at least
    REHEARSAL_FLOOR."""
    return max(REHEARSAL_FLOOR, 1.0 - ev[cell].lower) if cell in ev else 1.0


def rehearsal_for(cell: str, mastered_path: list[str], ev: dict[str, CellEvidence]) -> tuple[Rehearsal, str]:
    """The target mix and the RECENT_MASTERED path cells mastered (`ever_mastered`) last before `cell`, without
    `cell`, each weighted by `rehearsal_weight` on the evidence `ev`."""
    before = [c for c in mastered_path if position(c) < position(cell)][-RECENT_MASTERED:]
    cells = [c for c in dict.fromkeys([*TARGET_MIX, *before]) if c != cell]
    weights = tuple(round(rehearsal_weight(c, ev), 3) for c in cells)
    uniform = len(set(weights)) <= 1  # stored without weights: the draws of a uniform rehearsal
    rehearsal = Rehearsal(cells=tuple(cells), share=REHEARSAL_SHARE, weights=() if uniform else weights)
    shares = ", ".join(f"{c} {100 * p:.0f}%" for c, p in zip(rehearsal.cells, rehearsal.probabilities(), strict=True))
    words = (
        f"Rehearsal: {100 * REHEARSAL_SHARE:.0f}% of the non-eps episodes on {shares} "
        "(the target mix, so the final task is trained from the start"
        + (", and the cells mastered most recently, so they are not forgotten" if before else "")
        + f"; each cell weighted by 1 - its success lower bound, at least {REHEARSAL_FLOOR:g}, unplayed 1, "
        "so the rehearsal goes where the target task is weakest)."
    )
    return rehearsal, words


def _rate(stage: StageSummary, cell: str, outcome: str) -> float:
    """A stage's rate of `outcome` on `cell` (summaries without per-cell rates: the stage's)."""
    return stage.rates_by_cell.get(cell, stage.rates)[outcome]


def _latest_on(stages: list[StageSummary], cell: str, n: int) -> list[StageSummary] | None:
    """The last `n` stages, when there are `n` and every one of them trained `cell`."""
    last = stages[-n:]
    return last if len(last) == n and all(s.cell == cell for s in last) else None


def _collision_rise(stages: list[StageSummary], cell: str) -> tuple[float, float] | None:
    """Collision rate on `cell` in the last two stages that trained it, when it rose by COLLISION_RISE or more."""
    on_cell = [s for s in stages if s.cell == cell][-2:]
    if len(on_cell) < 2 or stages[-1] is not on_cell[-1]:
        return None
    before, now = (_rate(s, cell, "collision") for s in on_cell)
    return (before, now) if now - before >= COLLISION_RISE else None


def _persistent_collisions(stages: list[StageSummary], cell: str) -> list[float] | None:
    """Collision rates on `cell` in the last WINDOW stages, when they all trained it and each exceeded
    PERSISTENT_COLLISION."""
    last = _latest_on(stages, cell, WINDOW)
    rates = [_rate(s, cell, "collision") for s in last or []]
    return rates if rates and min(rates) > PERSISTENT_COLLISION else None


def _plateau(stages: list[StageSummary], cell: str) -> tuple[float, float] | None:
    """Success on `cell` at the start and end of its last PLATEAU_STAGES stages, when they are the latest stages
    and gained less than PLATEAU_GAIN."""
    last = _latest_on(stages, cell, PLATEAU_STAGES)
    if last is None:
        return None
    first, now = (_rate(s, cell, "success") for s in (last[0], last[-1]))
    return (first, now) if now - first < PLATEAU_GAIN else None


def plan_curriculum(memory: Memory) -> CurriculumPlan:
    """The next stage's cell and rehearsal from the memory's last WINDOW stages (see the module docstring).

    Whether the last stage was a step back is the rules' own verdict on the stages before it, replayed stage by
    stage from the same memory: a move to an easier cell that was no step back (a review pick, a reviewer's
    choice) does not stop the next one.
    """
    stages = memory.stages
    stepped, seen = False, set()  # seen: cells mastered after some stage so far (`ever_mastered`, kept as it grows)
    for k in range(1, len(stages)):
        seen |= mastered_cells(stages[:k])
        earlier = _plan(stages[:k], stepped, seen)
        stepped = earlier.verdict == "step_back" and stages[k].cell == earlier.cell
    return _plan(stages, stepped, seen | mastered_cells(stages))


def _plan(stages: list[StageSummary], stepped_back: bool, seen: set[str]) -> CurriculumPlan:
    """The plan after `stages`, given whether the last of them trained a step back of these rules and the cells
    mastered after any of them."""
    if not stages:
        rehearsal, words = rehearsal_for(PROGRESSION[0], [], {})
        return CurriculumPlan(
            "start", PROGRESSION[0], rehearsal, ["No training yet: start on the easiest cell.", words]
        )
    ev = evidence(stages)
    current = stages[-1].cell
    pos = position(current)
    behind = PROGRESSION[math.ceil(pos) - 1] if pos >= 1 else PROGRESSION[0]  # the path cell a step back goes to
    cur = ev.get(current) or CellEvidence(current, 0, 0.0, 0.0, 0.0)
    lines = [
        f"Evidence over the last {min(WINDOW, len(stages))} stage(s): " + "; ".join(e.words() for e in ev.values())
    ]
    rise = _collision_rise(stages, current)
    persisting = _persistent_collisions(stages, current)
    mastered = mastered_cells(stages)
    mastered_path = [c for c in PROGRESSION if c in seen]  # ever_mastered(stages), without judging every prefix again
    path_done = PROGRESSION[-1] in mastered_path
    plateau = _plateau(stages, current)
    failing = cur.success < STEP_BACK_AT and cur.collision >= cur.timeout
    step_back = []  # why the policy should step back, in order of precedence (the first one is said)
    if failing:
        step_back.append(
            f"Success on {current} is below {100 * STEP_BACK_AT:.0f}% with collisions dominating: step back to "
            f"{behind}."
        )
    if rise and current not in mastered:
        step_back.append(
            f"Collisions on {current} rose from {100 * rise[0]:.0f}% to {100 * rise[1]:.0f}% since its previous "
            f"stage (a rise of {100 * COLLISION_RISE:.0f} points or more): step back to {behind}."
        )
    if persisting and current not in mastered:
        shown = ", ".join(f"{100 * r:.0f}%" for r in persisting)
        step_back.append(
            f"Collisions on {current} stayed above {100 * PERSISTENT_COLLISION:.0f}% on each of its last {WINDOW} "
            f"stages ({shown}): more of it is not teaching the policy to avoid traffic; step back to {behind}, "
            "where it can learn that with fewer crashes."
        )
    if step_back and pos > 0 and stepped_back:  # hold, not slide further down the path
        lines.append(f"{step_back[0][:-1]}, but the last stage stepped back already: no second step back in a row.")
    if step_back and pos > 0 and not stepped_back:
        verdict, cell = "step_back", behind
        lines.append(step_back[0])
    elif path_done:
        verdict, cell = "review", _weakest_target(ev)
        lines.append(f"The path is done ({PROGRESSION[-1]} mastered): train the weakest target-mix cell, {cell}.")
    elif current in mastered or (plateau and pos < len(PROGRESSION) - 1):
        ahead = [c for c in PROGRESSION if position(c) > pos]
        nxt = next((c for c in ahead if c not in mastered), None)
        skipped = ahead[: ahead.index(nxt)] if nxt else ahead
        if current in mastered:
            lines.append(f"{current} is mastered (success lower bound >= {100 * MASTERED_AT:.0f}%).")
        else:
            lines.append(
                f"{current} has plateaued: success {100 * plateau[0]:.0f}% -> {100 * plateau[1]:.0f}% over its last "
                f"{PLATEAU_STAGES} stages (a gain below {100 * PLATEAU_GAIN:.0f} points); move on."
            )
        if skipped and nxt:
            lines.append(f"Skipped as already mastered: {', '.join(skipped)}.")
        if nxt is not None:
            verdict, cell = "advance", nxt
            lines.append(f"Advance to {cell}, the next cell on the path not mastered yet.")
        else:
            verdict, cell = "review", _weakest_target(ev)
            lines.append(f"The path is done ({PROGRESSION[-1]} mastered): train the weakest target-mix cell, {cell}.")
    else:
        verdict, cell = "hold", current
        lines.append(
            f"{current} is not mastered yet (success lower bound {100 * cur.lower:.0f}% < {100 * MASTERED_AT:.0f}%): "
            "hold it."
        )
    rehearsal, words = rehearsal_for(cell, mastered_path, ev)
    return CurriculumPlan(verdict, cell, rehearsal, [*lines, words])


def _weakest_target(ev: dict[str, CellEvidence]) -> str:
    """The target-mix cell with the lowest success lower bound (an unplayed cell counts as 0; ties: the harder)."""
    return min(reversed(TARGET_MIX), key=lambda c: ev[c].lower if c in ev else 0.0)
