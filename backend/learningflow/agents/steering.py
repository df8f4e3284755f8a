"""What the rule-based team takes from a reviewer's latest feedback, and what it cannot act on (said, never
glossed over): a next cell named in the structured form or in the comment, and per reward component a
direction. Free text beyond a cell name is read only by an LLM team."""

from __future__ import annotations

import re
from dataclasses import dataclass, field

from learningflow.agents.memory import Memory, ReviewerNote
from learningflow.sim.curriculum import DENSITIES, MOTION_MODES

CELL_IN_TEXT = re.compile(rf"\b({'|'.join(DENSITIES)})\s*/\s*({'|'.join(MOTION_MODES)})\b", re.IGNORECASE)


@dataclass(frozen=True)
class Steering:
    """The reviewer's feedback for this round as the rule-based team acts on it."""

    note: ReviewerNote | None = None
    cell_request: str = ""  # a cell key, or easier / harder / same ("" = none)
    cell_source: str = ""  # "the form" or "the comment"
    components: dict[str, str] = field(default_factory=dict)  # component -> raise / lower / keep

    @property
    def free_text_only(self) -> bool:
        """A comment with nothing the rule-based team can act on."""
        return self.note is not None and bool(self.note.comment.strip()) and not (self.cell_request or self.components)


def cell_named_in(text: str) -> str:
    """The last curriculum cell a comment names ("" if none): "... is fine, but please try low/normal" asks
    for low/normal, so the last mention is the request."""
    found = CELL_IN_TEXT.findall(text or "")
    return f"{found[-1][0].lower()}/{found[-1][1].lower()}" if found else ""


def latest_feedback(memory: Memory, stage_index: int) -> Steering:
    """The feedback this round must act on: the latest person's decision, if it is a rejection (or re-plan)
    of this stage's proposal or an approval of the previous stage's; older feedback was acted on before."""
    if not memory.feedback:
        return Steering()
    note = memory.feedback[-1]
    approval = note.action in ("approve", "edit_approve")
    replanned_here = not approval and note.stage_index == stage_index  # a rejection or re-plan of this stage
    if not replanned_here and not (approval and note.stage_index == stage_index - 1):
        return Steering()
    if note.next_cell:
        return Steering(note, note.next_cell, "the form", dict(note.components))
    named = cell_named_in(note.comment)
    return Steering(note, named, "the comment" if named else "", dict(note.components))
