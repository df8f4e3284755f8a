"""Response bodies of the HTTP API: what the JSON routes return, for the OpenAPI schema and its clients.

Each model lists every key its route returns (a response model drops keys it does not know), in the order
the views build them: `reports.views` (run_view, proposal_view, decision_view, agent_call_view, audit_trail),
`reports.series.run_series`, `reward.EditCheck`, and the routes' own small dicts. Times the views format
themselves are `str` (ISO 8601, as `datetime.isoformat()` wrote them); times passed on as `datetime` values
are `Timestamp`. Neither claims `format: date-time`: stored times have no UTC offset, which RFC 3339 wants.
"""

from __future__ import annotations

from datetime import datetime
from typing import Annotated, Any, Literal

from pydantic import BaseModel, Field, WithJsonSchema

from learningflow.rl.settings import EpsSchedule
from learningflow.store.models import ApprovalMode, DecisionAction, ProposalStatus, Role, RunControl, RunState

Timestamp = Annotated[datetime, WithJsonSchema({"type": "string", "description": "ISO 8601 date and time"})]
IsoTime = Annotated[str, Field(description="ISO 8601 date and time")]
STAGE_INDEX = "the stage, numbered from 0 as everywhere (pages, reports, CLI): stage 0 is the first"


# --- meta ---------------------------------------------------------------------------------------------------


class Health(BaseModel):
    status: Literal["ok"]
    version: str


class Scenarios(BaseModel):
    """The scenario names and the curriculum cells (`<traffic>/<behaviour>` keys), easy to hard."""

    scenarios: list[str]
    cells: list[str]


# --- runs -----------------------------------------------------------------------------------------------------


class RunView(BaseModel):
    """A run as the list, the dashboard and the controls show it (`reports.views.run_view`)."""

    id: int
    name: str
    experiment_id: int | None = Field(description="the experiment this run is a grid point of, if any")
    scenario: str
    method: str
    algorithm: str
    agent_team: str
    approval_mode: ApprovalMode
    state: RunState
    control: RunControl = Field(description='a pause or stop requested for the next stage boundary, or ""')
    error: str
    stage_episodes: int
    reward_interval: int
    eps_schedule: EpsSchedule
    curriculum: bool = Field(description="False: eps is 1, every episode a target-mix cell")
    active_cell: str
    timesteps_done: int
    seed: int
    n_envs: int | None = Field(
        description="environment processes every stage trains with (None: stored before "
        "runs kept it, the worker's cores)"
    )
    tags: list[str] = Field(description="a person's labels")
    notes: str
    archived: bool = Field(description="hidden from the runs list unless asked for (archived=true)")
    created_at: IsoTime
    episodes_done: int
    total_episodes: int
    stages_done: int
    total_stages: int
    current_stage_episodes: int


class ProposalView(BaseModel):
    """A proposal with `stale` (the run moved past its stage) and `actionable` (`reports.views.proposal_view`)."""

    id: int
    run_id: int
    stage_index: int = Field(description=STAGE_INDEX)
    status: ProposalStatus
    stale: bool
    actionable: bool
    recoverable: bool = Field(description="a failed round a reviewer can re-plan or approve with their own reward")
    team_label: str
    curriculum_cell: str
    rehearsal: dict[str, Any] = Field(
        default_factory=dict, description="cells replayed beside curriculum_cell, their share and weights ({}: none)"
    )
    curriculum_analysis: str
    curriculum_rationale: str
    reward_analysis: str
    reward_code: str
    base_reward_code: str
    diff: str
    reward_revised: bool = Field(description="whether this round wrote a reward program")
    next_reward_stage: int | None = Field(description="the next stage that revises the reward, if any")
    candidates: list[dict[str, Any]] = Field(description="every reward candidate of the round, with checks and rank")
    error: str
    created_at: IsoTime


class DecisionView(BaseModel):
    """An approval or rejection: who, what, and the proposed and final code (`reports.views.decision_view`)."""

    id: int
    proposal_id: int
    action: DecisionAction
    actor: str
    comment: str
    code_hash: str
    proposed_code: str
    final_code: str
    diff: str
    proposed_cell: str
    final_cell: str = Field(description="the cell the stage trained on (the reviewer's choice, if any)")
    eps: float | None = Field(description="the stage's eps the reviewer set; null: the run's schedule")
    feedback: dict[str, Any] = Field(description="structured feedback: next_cell, components {name: direction}")
    changes: list[str] = Field(description="what the decision changed or asked for, one line each")
    created_at: IsoTime


class RunDetail(RunView):
    """A run with its latest proposal and every decision so far."""

    latest_proposal: ProposalView | None
    decisions: list[DecisionView]


class EpisodeView(BaseModel):
    """One training episode (the stored row without its ids)."""

    stage_index: int = Field(description=STAGE_INDEX)
    index: int
    outcome: str = Field(description="success / collision / timeout")
    ret: float
    components: dict[str, Any] = Field(description="the reward components, summed over the episode")
    length: int
    cell: str
    eps_pick: bool
    timestep: int
    wall_time: float


class SeriesTimeline(BaseModel):
    """The curriculum timeline: one entry per (bin, cell, eps pick) group."""

    bin: list[int]
    cell: list[str]
    eps_pick: list[bool]
    count: list[int]


class StageMark(BaseModel):
    """Where a stage begins on the charts' episode axis, and what it trained (`reports.series.stage_marks`)."""

    stage_index: int = Field(description=STAGE_INDEX)
    first_episode: int
    proposal_id: int
    reward_revised: bool = Field(description="the stage trained another reward than the stage before")
    cell: str


class SeriesView(BaseModel):
    """Chart curves in bins of `width` consecutive episodes (`reports.series.run_series`)."""

    width: int
    episodes: int
    last_index: int
    bin: list[int]
    count: list[int]
    success: list[int]
    collision: list[int]
    timeout: list[int]
    ret: list[float]
    stage: list[int]
    eps: list[float]
    components: dict[str, list[float | None]] = Field(description="mean of every reward component per bin")
    timeline: SeriesTimeline
    timestep: list[int] = Field(description="env timesteps done at the end of each bin (the timestep axis)")
    wall: list[float] = Field(description="training seconds at the end of each bin, stages end to end (wall axis)")
    stage_offsets: dict[str, float] = Field(description="where each stage starts on the wall axis, s")
    marks: list[StageMark] = Field(description="every started stage: where it begins, its proposal, new reward?")


# --- proposals and review -------------------------------------------------------------------------------------


class _AgentCallFields(BaseModel):
    """The stored fields of an agent call every view shows (prompt and response texts are read one by one)."""

    id: int
    run_id: int
    proposal_id: int | None
    role: str
    provider: str
    model: str
    parsed: dict[str, Any]
    latency_ms: float
    prompt_tokens: int
    completion_tokens: int
    cost_usd: float
    error: str


class AgentCallSummary(_AgentCallFields):
    """An agent call of a proposal: the stored row without prompt and response."""

    created_at: Timestamp


class ProposalDetail(ProposalView):
    """A proposal with the agent calls that made it."""

    agent_calls: list[AgentCallSummary]


class ApproveResult(BaseModel):
    proposal_id: int
    status: Literal["approved"]
    stage_index: int = Field(description="the stage the approval queued for training (stages are numbered from 0)")


class RejectResult(BaseModel):
    proposal_id: int
    status: Literal["rejected"]


class RunDeleted(BaseModel):
    run_id: int
    deleted: Literal[True]


class ReplanResult(BaseModel):
    proposal_id: int
    status: Literal["replanned"]
    decision_id: int = Field(description="the audit entry of the re-plan")


class EditErrorView(BaseModel):
    line: int | None = Field(description="1-based line of the edited code, None when the error has no line")
    message: str


class EditCheckView(BaseModel):
    """The verdict on edited reward code: errors block the approval, warnings inform the reviewer."""

    ok: bool
    errors: list[EditErrorView]
    warnings: list[str]


class AuditEntry(BaseModel):
    """A decision or a control (policy change, pause, resume, stop): who, when, what, hash, comment."""

    when: IsoTime
    actor: str
    action: str
    proposal_id: int | None
    code_hash: str
    comment: str
    diff: str
    changes: list[str] = Field(description="curriculum edit, eps, reward edit, structured feedback")


class AgentCallView(_AgentCallFields):
    """An agent call without its prompt and response texts (`reports.views.agent_call_view`)."""

    created_at: IsoTime
    tokens: int = Field(description="prompt_tokens + completion_tokens")


class AgentCallDetail(AgentCallView):
    """An agent call with its prompt and response texts."""

    prompt: str
    response: str


# --- evaluations and replays ----------------------------------------------------------------------------------


class EvaluationStarted(BaseModel):
    run_id: int
    state: Literal["evaluating"]
    cells: int = Field(description="cell tasks queued")
    checkpoint: str


class EvaluationView(BaseModel):
    """A stored S/C/TO evaluation matrix of a checkpoint (cells: scenario, density, outcome counts)."""

    id: int
    run_id: int
    checkpoint: str
    algorithm: str
    episodes_per_cell: int
    cells: list[dict[str, Any]]
    seconds: float
    budget: int | None = Field(None, description="the episode budget whose policy this is (None: asked for by hand)")
    selection: dict[str, Any] = Field(
        default_factory=dict, description="how the checkpoint was chosen among the run's last ones ({}: the latest)"
    )
    created_at: Timestamp


class ReplayView(BaseModel):
    """A recorded episode of a stage's checkpoint, without its frames."""

    id: int
    run_id: int
    stage_index: int = Field(description=STAGE_INDEX)
    cell: str
    seed: int
    outcome: str
    frames: int
    proposal_id: int | None = Field(description="with candidate: played by that reward candidate's policy")
    candidate: int | None
    label: str = Field(description="how the page names it: id, policy, cell, seed, outcome, frames")
    created_at: IsoTime


class PreferenceView(BaseModel):
    """A reviewer's choice between two recorded episodes of a run."""

    id: int
    run_id: int
    better: ReplayView
    worse: ReplayView
    tags: list[str]
    comment: str
    actor: str
    created_at: IsoTime


class ReplayDetail(ReplayView):
    """A recorded episode with its data: lanes, frames, vehicle size."""

    data: dict[str, Any]


# --- accounts -------------------------------------------------------------------------------------------------


class Me(BaseModel):
    """Who is calling, and how they signed in."""

    username: str
    role: Role
    via: Literal["session", "token"]


class TokenView(BaseModel):
    """An API token (never its value, except once in `TokenCreated`)."""

    id: int
    name: str
    created_at: Timestamp
    last_used_at: Timestamp | None


class TokenCreated(TokenView):
    token: str = Field(description="the token's value, shown in this response only")


class TokenRevoked(BaseModel):
    id: int
    revoked: Literal[True]


class UserView(BaseModel):
    id: int
    username: str
    role: Role
    disabled: bool
    must_change_password: bool = Field(description="an admin reset it: the next login must choose a new one")
