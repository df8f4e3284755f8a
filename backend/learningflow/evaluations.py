"""Evaluation of a run's final policy (or its policy at each budget) as the S/C/TO matrix, one task per cell.

`start` validates and moves the run to `evaluating`; the caller fans the cell jobs out (a Celery
chord across workers): first the validation cells of checkpoints the run's selection rule must compare
(`record_validation`, then `complete` chooses), then every target's cells; `finish` stores the matrices and
`fail` records why they could not be made.
Either way the run returns to the state it had before, so a person can act on it.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from pathlib import Path

from sqlmodel import select

from learningflow import events
from learningflow.rl.evaluation import EVAL_SEED_BASE, matrix_jobs
from learningflow.rl.selection import Candidate, Selection, candidates, choose, validation_record
from learningflow.runs import Conflict, WorkflowError, get_run, set_state
from learningflow.sim.scenarios import PAPER_SCENARIOS, get_scenario
from learningflow.store.db import session_scope
from learningflow.store.models import Checkpoint, Evaluation, RunState

EVALUABLE = {RunState.done, RunState.stopped, RunState.paused, RunState.awaiting_review}


@dataclass
class EvaluationPlan:
    """What to evaluate: each target (a budget's policy) is its `jobs` slice, target-major; while `validation` holds
    jobs, the targets are chosen only once those validation cells are stored (`complete`)."""

    run_id: int
    previous_state: str
    targets: list[dict]  # {"budget": int | None, "checkpoint": path, "selection": {...}}
    jobs: list[dict]  # evaluate_cell kwargs of every target's cells
    validation: list[dict] = field(default_factory=list)  # evaluate_cell kwargs of the checkpoints to validate
    request: dict = field(default_factory=dict)  # start()'s arguments, to finish the plan after the validation

    @property
    def checkpoint(self) -> str:
        """The first target's checkpoint ("" while it waits for the validation)."""
        return self.targets[0]["checkpoint"] if self.targets else ""


def start(
    run_id: int,
    episodes_per_cell: int,
    scenarios: list[str] | None = None,
    seed_base: int = EVAL_SEED_BASE,
    budgets: list[int] | None = None,
) -> EvaluationPlan:
    """Check the run can be evaluated now and mark it `evaluating`; returns the cells to fan out.

    `budgets`: the policy of each budget (None: the run's final policy now), chosen by the run's selection rule."""
    try:
        for name in scenarios or []:
            get_scenario(name)
    except ValueError as exc:
        raise WorkflowError(str(exc)) from None
    request = {
        "episodes_per_cell": episodes_per_cell,
        "scenarios": scenarios,
        "seed_base": seed_base,
        "budgets": budgets or [None],
    }
    with session_scope() as session:
        run = get_run(session, run_id)
        if run.state not in EVALUABLE:
            raise Conflict(
                f"run {run_id} is {run.state}; evaluate it when it is one of: {', '.join(sorted(EVALUABLE))}"
            )
        if not request["scenarios"]:  # the paper's two scenarios, and the run's own
            request["scenarios"] = list(dict.fromkeys([*PAPER_SCENARIOS, run.scenario]))
        plan = _plan(session, run, request, RunState(run.state))
        set_state(session, run, RunState.evaluating)
    events.announce(run_id)
    return plan


def _plan(session, run, request: dict, previous_state: RunState) -> EvaluationPlan:
    """The validation still missing, or (none missing) every target with its cells."""
    selection = _selection(run)
    stored = candidates_of(session, run.id)
    if not stored:
        raise WorkflowError(f"run {run.id} has no checkpoint yet: train at least one stage first")
    pools = {}
    for budget in request["budgets"]:
        pool = candidates(stored, run.total_episodes if budget is None else budget, selection)
        if not pool:
            raise WorkflowError(f"run {run.id} has no checkpoint within {budget} episodes")
        pools[budget] = pool
    unvalidated = list(  # in stage order, each once
        dict.fromkeys(
            c.path for pool in pools.values() for c in pool if selection.active and not c.validated_by(selection)
        )
    )
    plan = EvaluationPlan(run.id, previous_state.value, [], [], request=request)
    if unvalidated:
        plan.validation = [
            job
            for path in unvalidated
            for job in matrix_jobs(path, [run.scenario], None, selection.episodes, seed_base=selection.seed)
        ]
        return plan
    for budget, pool in pools.items():
        chosen, record = choose(pool, selection)
        plan.targets.append({"budget": budget, "checkpoint": chosen.path, "selection": record})
        try:
            plan.jobs += matrix_jobs(
                chosen.path, request["scenarios"], None, request["episodes_per_cell"], seed_base=request["seed_base"]
            )
        except ValueError as exc:
            raise WorkflowError(str(exc)) from None
    return plan


def _selection(run) -> Selection:
    """The run's rule for its final policy (runs stored before the rule: the latest checkpoint)."""
    return Selection.model_validate(run.selection or {})


def candidates_of(session, run_id: int) -> list[Candidate]:
    """Every stored checkpoint of a run as the selection rule sees it."""
    rows = session.exec(select(Checkpoint).where(Checkpoint.run_id == run_id)).all()
    return [Candidate(r.stage_index, r.episodes, r.path, r.validation) for r in rows]


def record_validation(run_id: int, jobs: list[dict], cells: list[dict]) -> None:
    """Store each validated checkpoint's success (cells arrive in the order of their jobs)."""
    with session_scope() as session:
        selection = _selection(get_run(session, run_id))
        by_path: dict[str, list[dict]] = {}
        for job, cell in zip(jobs, cells, strict=True):
            by_path.setdefault(job["checkpoint"], []).append(cell)
        for row in session.exec(select(Checkpoint).where(Checkpoint.run_id == run_id)).all():
            if row.path in by_path:
                row.validation = validation_record(selection, by_path[row.path])
                session.add(row)


def complete(plan: EvaluationPlan) -> EvaluationPlan:
    """The plan's targets and cells, now that its validation is stored."""
    with session_scope() as session:
        run = get_run(session, plan.run_id)
        done = _plan(session, run, plan.request, RunState(plan.previous_state))
    if done.validation:
        raise WorkflowError(f"run {plan.run_id}: the validation of its checkpoints was not stored")
    return done


def finish(run_id: int, previous_state: str, targets: list[dict] | str, cells: list[dict]) -> list[int]:
    """Store one matrix per target (its slice of `cells`) and put the run back; returns the evaluation ids."""
    from learningflow.rl.checkpoint import read_checkpoint

    if isinstance(targets, str):  # a task queued before budgets existed: one target, its checkpoint
        targets = [{"budget": None, "checkpoint": targets, "selection": {}}]
    size = len(cells) // max(len(targets), 1)
    ids = []
    with session_scope() as session:
        run = get_run(session, run_id)
        for i, target in enumerate(targets):
            part = cells[i * size : (i + 1) * size]
            row = Evaluation(
                run_id=run_id,
                checkpoint=target["checkpoint"],
                algorithm=read_checkpoint(Path(target["checkpoint"])).state.algorithm,
                episodes_per_cell=part[0]["episodes"] if part else 0,
                cells=part,
                seconds=max((c["seconds"] for c in part), default=0.0),
                budget=target["budget"],
                selection=target["selection"],
            )
            session.add(row)
            session.flush()
            events.record(session, run_id, "evaluation", {"evaluation_id": row.id, "budget": target["budget"]})
            ids.append(row.id)
        set_state(session, run, RunState(previous_state))
    events.announce(run_id)
    return ids


def validate_here(run_id: int, processes: int | None = None) -> None:
    """Validate, in local processes, the checkpoints the run's selection rule compares for its final policy (for
    `learningflow train`, which has no workers); nothing to do when the rule takes the latest."""
    from learningflow.rl.evaluation import run_jobs_here

    with session_scope() as session:
        run = get_run(session, run_id)
        request = {"episodes_per_cell": 1, "scenarios": [run.scenario], "seed_base": EVAL_SEED_BASE, "budgets": [None]}
        plan = _plan(session, run, request, RunState(run.state))
    cells = run_jobs_here(plan.validation, processes)
    record_validation(run_id, plan.validation, [asdict(c) for c in cells])


def final_checkpoint(run_id: int) -> tuple[str, dict] | None:
    """The run's final policy now: its selection rule over the checkpoints (the latest where some candidate is not
    validated, with the reason in the record); None without any checkpoint."""
    with session_scope() as session:
        run = get_run(session, run_id)
        selection = _selection(run)
        pool = candidates(candidates_of(session, run_id), run.total_episodes, selection)
    if not pool:
        return None
    try:
        chosen, record = choose(pool, selection)
    except ValueError as exc:
        return pool[-1].path, {"rule": f"the latest checkpoint ({exc})"}
    return chosen.path, record


def fail(run_id: int, previous_state: str, reason: str) -> None:
    """A cell failed: the run goes back to where it was, with the reason shown."""
    put_back(run_id, previous_state, error=f"evaluation failed: {reason}")


def put_back(run_id: int, previous_state: str, error: str = "") -> None:
    """The run leaves `evaluating` for the state it had before (with `error` shown, if any)."""
    with session_scope() as session:
        run = get_run(session, run_id)
        set_state(session, run, RunState(previous_state), error=error)
    events.announce(run_id)
