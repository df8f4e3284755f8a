"""SQLModel tables: runs, stages, proposals, decisions, episodes, agent calls, checkpoints, events."""

from __future__ import annotations

from datetime import UTC, datetime
from enum import StrEnum

from sqlalchemy import JSON, Column, Text, UniqueConstraint
from sqlmodel import Field, SQLModel

from learningflow.rl.schedule import REWARD_INTERVAL


def utcnow() -> datetime:
    return datetime.now(UTC)


class RunState(StrEnum):
    planning = "planning"
    awaiting_review = "awaiting_review"
    training = "training"
    evaluating = "evaluating"
    paused = "paused"
    stopped = "stopped"
    failed = "failed"
    done = "done"


class ApprovalMode(StrEnum):
    manual = "manual"  # a person decides curriculum and reward
    auto_curriculum = "auto_curriculum"  # automatic when only the curriculum changes; a person reviews reward edits
    auto = "auto"  # fully automatic (the paper's mode)


class RunControl(StrEnum):
    """A pause or stop requested by a person, acted on at the next safe point (a stage boundary)."""

    none = ""
    pause = "pause"
    stop = "stop"


class ControlAction(StrEnum):
    """What a person asks of a living run."""

    pause = "pause"
    resume = "resume"
    stop = "stop"


class ProposalStatus(StrEnum):
    pending = "pending"
    approved = "approved"
    rejected = "rejected"
    stale = "stale"
    failed = "failed"


class StageState(StrEnum):
    queued = "queued"  # approved, waiting for a worker
    running = "running"  # held by a worker (its heartbeat renews the lease)
    done = "done"  # trained, checkpoint stored
    failed = "failed"


class DecisionAction(StrEnum):
    approve = "approve"
    edit_approve = "edit_approve"  # approved with the reviewer's edited reward code
    reject = "reject"
    replan = "replan"  # a failed round planned again (possibly by another agent team)


class Experiment(SQLModel, table=True):
    """A grid of ordinary runs (scenarios x methods x algorithms x seeds) with one budget, evaluated alike."""

    id: int | None = Field(default=None, primary_key=True)
    name: str = Field(max_length=200)
    created_by: str = Field(default="", max_length=100)
    spec: dict = Field(default_factory=dict, sa_column=Column(JSON, nullable=False))  # schemas.ExperimentCreate
    created_at: datetime = Field(default_factory=utcnow)


class Run(SQLModel, table=True):
    id: int | None = Field(default=None, primary_key=True)
    experiment_id: int | None = Field(default=None, foreign_key="experiment.id", index=True)
    name: str = Field(max_length=200)
    scenario: str = Field(max_length=50)
    method: str = Field(default="learningflow", max_length=50)
    agent_team: str = Field(default="offline", max_length=50)
    total_episodes: int
    stage_episodes: int
    approval_mode: str = Field(default=ApprovalMode.manual, max_length=20)
    state: str = Field(default=RunState.planning, max_length=20, index=True)
    control: str = Field(default=RunControl.none, max_length=10)
    episodes_done: int = 0
    timesteps_done: int = 0
    stages_done: int = 0
    active_reward_code: str = Field(default="", sa_column=Column(Text, nullable=False, default=""))
    active_cell: str = Field(default="", max_length=50)
    error: str = Field(default="", sa_column=Column(Text, nullable=False, default=""))
    seed: int = 0
    algorithm: str = Field(default="ppo", max_length=10)  # ppo / a2c / dqn / sac
    reward_candidates: int = 1  # K reward programs drawn per planning round
    rank_episodes: int = 4  # episodes of the short evaluation ranking them when K > 1
    reward_interval: int = REWARD_INTERVAL  # N_R: episodes between reward revisions
    eps_schedule: dict = Field(default_factory=dict, sa_column=Column(JSON, nullable=False))  # rl.settings.EpsSchedule
    # how the run's final policy is chosen (rl.selection.Selection as JSON; {}: its latest checkpoint)
    selection: dict = Field(default_factory=dict, sa_column=Column(JSON, nullable=False, default=dict))
    # environment processes of every stage (rl.envs.NEnvs); None: stored before, the worker's cores
    n_envs: int | None = None
    created_at: datetime = Field(default_factory=utcnow)
    updated_at: datetime = Field(default_factory=utcnow)
    tags: list = Field(default_factory=list, sa_column=Column(JSON, nullable=False, default=list))  # a person's labels
    notes: str = Field(default="", sa_column=Column(Text, nullable=False, default=""))  # free text about the run
    archived: bool = False  # hidden from the runs list unless asked for


class Stage(SQLModel, table=True):
    __table_args__ = (UniqueConstraint("run_id", "index"),)
    id: int | None = Field(default=None, primary_key=True)
    run_id: int = Field(foreign_key="run.id", index=True)
    index: int
    proposal_id: int = Field(foreign_key="proposal.id")
    state: str = Field(default=StageState.queued, max_length=20)
    episodes: int = 0
    started_at: datetime | None = None
    finished_at: datetime | None = None
    error: str = Field(default="", sa_column=Column(Text, nullable=False, default=""))
    heartbeat_at: datetime | None = None  # renewed while a worker holds the stage; stale = the worker is gone
    attempts: int = 0  # how many times a worker claimed it (>1 after a lost worker)


class Proposal(SQLModel, table=True):
    id: int | None = Field(default=None, primary_key=True)
    run_id: int = Field(foreign_key="run.id", index=True)
    stage_index: int  # the stage this proposal would configure
    status: str = Field(default=ProposalStatus.pending, max_length=20)
    team_label: str = Field(max_length=100)
    curriculum_cell: str = Field(max_length=50)
    curriculum_analysis: str = Field(sa_column=Column(Text, nullable=False))
    curriculum_rationale: str = Field(sa_column=Column(Text, nullable=False))
    reward_analysis: str = Field(sa_column=Column(Text, nullable=False))
    reward_code: str = Field(sa_column=Column(Text, nullable=False))
    base_reward_code: str = Field(default="", sa_column=Column(Text, nullable=False, default=""))
    error: str = Field(default="", sa_column=Column(Text, nullable=False, default=""))
    # every reward candidate of the round: code, checks, short evaluation and rank (for the reviewer)
    candidates: list = Field(default_factory=list, sa_column=Column(JSON, nullable=False, default=list))
    # cells replayed beside curriculum_cell and their share (rl.curriculum.Rehearsal; {}: none)
    rehearsal: dict = Field(default_factory=dict, sa_column=Column(JSON, nullable=False, default=dict))
    created_at: datetime = Field(default_factory=utcnow)


class Decision(SQLModel, table=True):
    id: int | None = Field(default=None, primary_key=True)
    run_id: int = Field(foreign_key="run.id", index=True)
    proposal_id: int = Field(foreign_key="proposal.id", index=True)
    action: str = Field(max_length=20)  # a DecisionAction
    actor: str = Field(max_length=100)
    comment: str = Field(default="", sa_column=Column(Text, nullable=False, default=""))
    code_hash: str = Field(default="", max_length=64)
    proposed_code: str = Field(default="", sa_column=Column(Text, nullable=False, default=""))
    final_code: str = Field(default="", sa_column=Column(Text, nullable=False, default=""))
    diff: str = Field(default="", sa_column=Column(Text, nullable=False, default=""))  # proposed -> final
    proposed_cell: str = Field(default="", max_length=50)
    final_cell: str = Field(default="", max_length=50)  # the cell the stage trains on (a reviewer may override)
    eps: float | None = None  # the stage's eps chosen by the reviewer; None: the run's eps schedule
    # structured feedback for the agents: {"next_cell": ..., "components": {name: raise/lower/keep}}
    feedback: dict = Field(default_factory=dict, sa_column=Column(JSON, nullable=False, default=dict))
    created_at: datetime = Field(default_factory=utcnow)


class Episode(SQLModel, table=True):
    __table_args__ = (UniqueConstraint("run_id", "index"),)
    id: int | None = Field(default=None, primary_key=True)
    run_id: int = Field(foreign_key="run.id", index=True)
    stage_index: int
    index: int  # episode number within the run, from 0
    outcome: str = Field(max_length=10)  # success / collision / timeout
    ret: float
    components: dict = Field(default_factory=dict, sa_column=Column(JSON, nullable=False))
    length: int
    cell: str = Field(max_length=50)
    eps_pick: bool = False
    timestep: int
    wall_time: float  # s since the stage started


class EpisodeRollup(SQLModel, table=True):
    """Sums over a block of consecutive episodes of a run, so chart series of long runs read few rows."""

    __tablename__ = "episode_rollup"
    __table_args__ = (UniqueConstraint("run_id", "block"),)
    id: int | None = Field(default=None, primary_key=True)
    run_id: int = Field(foreign_key="run.id", index=True)
    block: int  # episode index // learningflow.store.rollup.WIDTH
    count: int = 0
    success: int = 0
    collision: int = 0
    timeout: int = 0
    ret_sum: float = 0.0
    stage_max: int = 0
    # {"sum": {component: sum}, "n": {component: episodes}, "cells": {"<cell>|<eps pick 0/1>": episodes}}
    sums: dict = Field(default_factory=dict, sa_column=Column(JSON, nullable=False))


class Replay(SQLModel, table=True):
    """One episode of a stage's checkpoint, recorded frame by frame for the bird's-eye replay."""

    id: int | None = Field(default=None, primary_key=True)
    run_id: int = Field(foreign_key="run.id", index=True)
    stage_index: int
    cell: str = Field(max_length=50)
    seed: int = 0
    outcome: str = Field(max_length=10)
    frames: int = 0
    data: dict = Field(default_factory=dict, sa_column=Column(JSON, nullable=False))  # lanes, frames, vehicle size
    # set when the episode was played by a reward candidate's short-evaluation policy, not a stage's checkpoint
    proposal_id: int | None = Field(default=None, foreign_key="proposal.id")
    candidate: int | None = None
    created_at: datetime = Field(default_factory=utcnow)


class Preference(SQLModel, table=True):
    """A reviewer's choice between two recorded episodes of a run: which is better, with optional tags."""

    id: int | None = Field(default=None, primary_key=True)
    run_id: int = Field(foreign_key="run.id", index=True)
    better_id: int = Field(foreign_key="replay.id")
    worse_id: int = Field(foreign_key="replay.id")
    tags: list = Field(default_factory=list, sa_column=Column(JSON, nullable=False, default=list))
    comment: str = Field(default="", sa_column=Column(Text, nullable=False, default=""))
    actor: str = Field(max_length=100)
    created_at: datetime = Field(default_factory=utcnow)


class AgentCall(SQLModel, table=True):
    id: int | None = Field(default=None, primary_key=True)
    run_id: int = Field(foreign_key="run.id", index=True)
    proposal_id: int | None = Field(default=None, foreign_key="proposal.id")
    role: str = Field(max_length=50)
    provider: str = Field(max_length=100)
    model: str = Field(default="", max_length=100)
    prompt: str = Field(sa_column=Column(Text, nullable=False))
    response: str = Field(sa_column=Column(Text, nullable=False))
    parsed: dict = Field(default_factory=dict, sa_column=Column(JSON, nullable=False))
    latency_ms: float = 0.0
    prompt_tokens: int = 0
    completion_tokens: int = 0
    cost_usd: float = 0.0
    error: str = Field(default="", sa_column=Column(Text, nullable=False, default=""))
    created_at: datetime = Field(default_factory=utcnow)


class Checkpoint(SQLModel, table=True):
    id: int | None = Field(default=None, primary_key=True)
    run_id: int = Field(foreign_key="run.id", index=True)
    stage_index: int
    path: str = Field(max_length=500)
    sha256: str = Field(max_length=64)
    episodes: int
    timesteps: int
    # success on the validation seeds (rl.selection): {seed, episodes, success, cells}; None: not validated
    validation: dict | None = Field(default=None, sa_column=Column(JSON, nullable=True))
    # numeric stack that trained it (rl.provenance): package versions, CPU; None: written before it was kept
    environment: dict | None = Field(default=None, sa_column=Column(JSON, nullable=True))
    created_at: datetime = Field(default_factory=utcnow)


class RunEvent(SQLModel, table=True):
    """Append-only log the live pages replay from (SSE id = this id)."""

    id: int | None = Field(default=None, primary_key=True)
    run_id: int = Field(foreign_key="run.id", index=True)
    kind: str = Field(max_length=20)  # episodes / state / proposal / decision
    payload: dict = Field(default_factory=dict, sa_column=Column(JSON, nullable=False))
    created_at: datetime = Field(default_factory=utcnow)


class Role(StrEnum):
    """What an account may do: viewer reads, reviewer decides and starts runs, admin manages users."""

    viewer = "viewer"
    reviewer = "reviewer"
    admin = "admin"


class User(SQLModel, table=True):
    __tablename__ = "app_user"
    id: int | None = Field(default=None, primary_key=True)
    username: str = Field(max_length=64, unique=True, index=True)
    password_hash: str = Field(max_length=200)  # argon2id; the password itself is never stored
    role: str = Field(default=Role.viewer, max_length=20)
    disabled: bool = False
    must_change_password: bool = False  # set by an admin's reset: the next login must choose a new password
    created_at: datetime = Field(default_factory=utcnow)


class WebSession(SQLModel, table=True):
    """A browser login; only the SHA-256 of the cookie value is stored."""

    id: int | None = Field(default=None, primary_key=True)
    user_id: int = Field(foreign_key="app_user.id", index=True)
    token_hash: str = Field(max_length=64, unique=True, index=True)
    created_at: datetime = Field(default_factory=utcnow)
    expires_at: datetime


class ApiToken(SQLModel, table=True):
    """A bearer token for the CLI and automation; only its SHA-256 is stored."""

    id: int | None = Field(default=None, primary_key=True)
    user_id: int = Field(foreign_key="app_user.id", index=True)
    name: str = Field(max_length=100)
    token_hash: str = Field(max_length=64, unique=True, index=True)
    created_at: datetime = Field(default_factory=utcnow)
    last_used_at: datetime | None = None
    revoked: bool = False


class Evaluation(SQLModel, table=True):
    """One S/C/TO evaluation matrix of a checkpoint (cells: scenario, density, outcome counts)."""

    id: int | None = Field(default=None, primary_key=True)
    run_id: int = Field(foreign_key="run.id", index=True)
    checkpoint: str = Field(sa_column=Column(Text, nullable=False))
    algorithm: str = Field(max_length=10)
    episodes_per_cell: int
    cells: list = Field(default_factory=list, sa_column=Column(JSON, nullable=False))
    seconds: float = 0.0
    budget: int | None = None  # the episode budget whose policy this is (experiments); None: asked for by hand
    # how the checkpoint was chosen among the last ones before the budget (rl.selection); {}: the latest
    selection: dict = Field(default_factory=dict, sa_column=Column(JSON, nullable=False, default=dict))
    created_at: datetime = Field(default_factory=utcnow)
