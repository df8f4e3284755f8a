"""Decode agent replies into typed results; anything malformed is an error the agent can act on."""

from __future__ import annotations

import json
import re

from learningflow.sim.curriculum import CurriculumCell


class DecodeError(ValueError):
    """An agent reply that does not have the required format."""


_JSON_BLOCK = re.compile(r"```(?:json)?\s*(\{.*?\})\s*```", re.DOTALL)


def decode_curriculum(text: str) -> tuple[CurriculumCell, str]:
    """Parse the curriculum generation reply: a JSON object {"cell": "density/motion", "rationale": str}."""
    blocks = _JSON_BLOCK.findall(text)
    raw = blocks[0] if len(blocks) == 1 else text.strip()
    if len(blocks) > 1:
        raise DecodeError("expected exactly one JSON object, found several fenced blocks")
    try:
        data = json.loads(raw)
    except json.JSONDecodeError as exc:
        raise DecodeError(f"curriculum reply is not a JSON object: {exc.msg} at position {exc.pos}") from None
    if not isinstance(data, dict) or set(data) != {"cell", "rationale"}:
        raise DecodeError('curriculum reply must be exactly {"cell": "<density>/<motion>", "rationale": "..."}')
    if not isinstance(data["rationale"], str) or not isinstance(data["cell"], str):
        raise DecodeError("curriculum reply: 'cell' and 'rationale' must be strings")
    try:
        cell = CurriculumCell.parse_key(data["cell"])
    except ValueError as exc:
        raise DecodeError(str(exc)) from None
    return cell, data["rationale"]
