"""Response bodies of the experiment routes (`learningflow.experiments`, `api.routes.experiments`), beside
`schemas.responses` (the run, review and account bodies)."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, Field

from learningflow.schemas.responses import IsoTime
from learningflow.store.models import RunState


class ExperimentView(BaseModel):
    """An experiment's line: its grid (`spec`, the lists resolved), state and how far its runs are."""

    id: int
    name: str
    created_by: str
    created_at: IsoTime
    preset: str | None
    preset_label: str
    status: Literal["running", "awaiting review", "paused", "stopped", "done"]
    runs: int
    finished: int = Field(description="runs done, failed or stopped")
    evaluated: int = Field(description="runs whose final checkpoint is evaluated (in the table)")
    excluded: int = Field(description="runs left out of the table (failed, stopped), each with its reason")
    spec: dict[str, Any]


class ExperimentRunView(BaseModel):
    id: int
    name: str
    scenario: str
    method: str
    algorithm: str
    seed: int
    state: RunState
    error: str
    episodes_done: int
    total_episodes: int
    evaluated: bool


class ExperimentDetail(BaseModel):
    """Everything the experiment page shows: Table I (`table.rows`, means with 95% t-intervals), the paired
    differences against vanilla (`table.differences`, bootstrap intervals and verdicts), the same at every equal
    budget (`budgets`), learning curves with
    episodes to 80% success on the target mix, and the curricula of the agents' runs."""

    generator: str
    experiment: ExperimentView
    eval_seeds: list[dict[str, Any]]
    runs: list[ExperimentRunView]
    table: dict[str, Any]
    budgets: list[dict[str, Any]] = Field(description="Table I of each equal budget's policies, smallest first")
    budget_to_target: list[dict[str, Any]] = Field(
        description="per method: the smallest budget whose policy reached the success target at high density"
    )
    curves: list[dict[str, Any]]
    curricula: list[dict[str, Any]]
    environments: list[dict[str, Any]] = Field(
        description="each numeric stack (package versions, CPU) the runs' checkpoints were trained under, with its "
        "runs; more than one: those runs do not reproduce each other bit for bit"
    )
    success_target: float = Field(description="% success on the target mix that counts for sample efficiency")


class ExperimentControlResult(BaseModel):
    experiment_id: int
    action: Literal["pause", "resume", "stop"]
    applied: list[int] = Field(description="runs the control reached")
    skipped: list[dict[str, Any]] = Field(description="runs it did not, each with the reason")
