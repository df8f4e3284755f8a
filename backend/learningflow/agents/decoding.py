"""Decode agent replies into typed results; anything malformed is an error the agent can act on."""

from __future__ import annotations

import json
import re
from dataclasses import dataclass

from pydantic import ValidationError

from learningflow.rl.curriculum import Rehearsal
from learningflow.sim.curriculum import CurriculumCell


class DecodeError(ValueError):
    """An agent reply that does not have the required format."""


_JSON_BLOCK = re.compile(r"```(?:json)?\s*(\{.*?\})\s*```", re.DOTALL)


@dataclass(frozen=True)
class CurriculumChoice:
    """A decoded curriculum reply: the stage's cell, why, and what it rehearses beside it."""

    cell: CurriculumCell
    rationale: str
    rehearsal: Rehearsal = Rehearsal()


CURRICULUM_FORMAT = (
    '{"cell": "<density>/<motion>", "rationale": "...", "rehearse": {"cells": [...], "share": <0-0.5>}} '
    '("rehearse" optional)'
)


def decode_curriculum(text: str) -> CurriculumChoice:
    """Parse the curriculum generation reply: a JSON object {"cell": "density/motion", "rationale": str} with an
    optional "rehearse": {"cells": [cell, ...], "share": fraction of the non-eps episodes}."""
    blocks = _JSON_BLOCK.findall(text)
    raw = blocks[0] if len(blocks) == 1 else text.strip()
    if len(blocks) > 1:
        raise DecodeError("expected exactly one JSON object, found several fenced blocks")
    try:
        data = json.loads(raw)
    except json.JSONDecodeError as exc:
        raise DecodeError(f"curriculum reply is not a JSON object: {exc.msg} at position {exc.pos}") from None
    if not isinstance(data, dict) or not {"cell", "rationale"} <= set(data) <= {"cell", "rationale", "rehearse"}:
        raise DecodeError(f"curriculum reply must be exactly {CURRICULUM_FORMAT}")
    if not isinstance(data["rationale"], str) or not isinstance(data["cell"], str):
        raise DecodeError("curriculum reply: 'cell' and 'rationale' must be strings")
    try:
        cell = CurriculumCell.parse_key(data["cell"])
    except ValueError as exc:
        raise DecodeError(str(exc)) from None
    raw_rehearsal = data.get("rehearse", {})
    if not isinstance(raw_rehearsal, dict):
        raise DecodeError(
            'curriculum reply: "rehearse" must be an object {"cells": [...], "share": <0-0.5>, "weights": [...]}'
        )
    try:
        rehearsal = Rehearsal.model_validate(raw_rehearsal)
    except ValidationError as exc:
        problems = "; ".join(f"{'.'.join(map(str, e['loc'])) or 'rehearse'}: {e['msg']}" for e in exc.errors())
        raise DecodeError(f"curriculum reply: rehearse: {problems.replace('Value error, ', '')}") from None
    return CurriculumChoice(cell, data["rationale"], rehearsal.without(cell.key))
