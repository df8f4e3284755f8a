"""Request bodies of the review: a decision on a proposal (approve with the reviewer's changes, reject, re-plan a
failed round), the structured feedback it carries, and a preference between two recorded episodes."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, StringConstraints, field_validator, model_validator

from learningflow.schemas.requests import AgentTeam, RequestBody, request_models
from learningflow.sim.curriculum import all_cell_keys

CELL_STEPS = ("easier", "harder", "same")  # a next cell relative to the one just trained


def _known_cell(value: str | None, steps: tuple[str, ...] = ()) -> str | None:
    if value is None or value in all_cell_keys() or value in steps:
        return value
    also = f", or {' / '.join(steps)}" if steps else ""
    raise ValueError(f"unknown curriculum cell {value!r}; valid cells: {', '.join(all_cell_keys())}{also}")


class Feedback(RequestBody):
    """Structured feedback the agents act on (the rule-based team obeys it): the next cell, and per reward
    component whether its weight should go up, down or stay."""

    next_cell: str | None = Field(default=None, description="a cell density/motion, or easier / harder / same")
    components: dict[str, Literal["raise", "lower", "keep"]] = Field(
        default_factory=dict, max_length=50, description="reward component -> raise / lower / keep"
    )

    @field_validator("next_cell")
    @classmethod
    def _cell(cls, value: str | None) -> str | None:
        return _known_cell(value, CELL_STEPS)

    @property
    def empty(self) -> bool:
        return self.next_cell is None and not self.components


class Approve(RequestBody):
    """Approve a proposal as it is, or with the reviewer's changes: edited reward code (or the active reward
    kept), another curriculum cell, this stage's eps; a failed round is approved only with what it lacks."""

    reward_code: str | None = Field(default=None, max_length=50_000)
    keep_active_reward: bool = Field(default=False, description="train on the active reward instead of the proposed")
    curriculum_cell: str | None = Field(default=None, description="train this cell instead of the proposed one")
    eps: float | None = Field(default=None, ge=0.0, le=1.0, description="this stage's eps (default: the schedule's)")
    comment: str = Field(default="", max_length=5_000)
    feedback: Feedback = Field(default_factory=Feedback)

    @field_validator("curriculum_cell")
    @classmethod
    def _cell(cls, value: str | None) -> str | None:
        return _known_cell(value)

    @model_validator(mode="after")
    def _one_reward(self) -> Approve:
        if self.keep_active_reward and self.reward_code is not None and self.reward_code.strip():
            raise ValueError("give either reward_code or keep_active_reward, not both")
        return self


class Reject(RequestBody):
    """Reject with what the agents should change: a comment, structured feedback, or both."""

    comment: str = Field(default="", max_length=5_000)
    feedback: Feedback = Field(default_factory=Feedback)

    @model_validator(mode="after")
    def _says_something(self) -> Reject:
        if not self.comment.strip() and self.feedback.empty:
            raise ValueError("a rejection needs a comment or structured feedback telling the agents what to change")
        return self


class Replan(RequestBody):
    """Plan a failed round again, by the same agent team or another one."""

    agent_team: AgentTeam | None = Field(default=None, description="switch the run to this team (default: keep)")
    comment: str = Field(default="", max_length=5_000)


PREFERENCE_TAGS = ("too timid", "unsafe gap", "good merge", "smooth", "hesitant", "aggressive lane change")


class PreferenceCreate(RequestBody):
    """Which of two recorded episodes of the run is better, with optional tags (suggested: PREFERENCE_TAGS)."""

    better: int = Field(ge=1, description="replay id of the better episode")
    worse: int = Field(ge=1, description="replay id of the worse episode")
    tags: list[Annotated[str, StringConstraints(strip_whitespace=True, min_length=1, max_length=40)]] = Field(
        default_factory=list, max_length=10
    )
    comment: str = Field(default="", max_length=2_000)

    @model_validator(mode="after")
    def _two_episodes(self) -> PreferenceCreate:
        if self.better == self.worse:
            raise ValueError("better and worse must be two different replays")
        return self


PARTS = (Feedback,)  # only ever nested in a body
REQUEST_MODELS = request_models(globals(), PARTS)
