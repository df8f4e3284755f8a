"""D_C: the curriculum reply is exactly one JSON object naming a cell of the curriculum set."""

from __future__ import annotations

import pytest
from learningflow.agents.decoding import DecodeError, decode_curriculum


@pytest.mark.parametrize(
    "text",
    [
        '{"cell": "low/normal", "rationale": "ok"}',
        '```json\n{"cell": "low/normal", "rationale": "ok"}\n```',
        'Here is my choice:\n```\n{"cell": "low/normal", "rationale": "ok"}\n```\n',
    ],
)
def test_one_object_decodes(text):
    cell, rationale = decode_curriculum(text)
    assert (cell.key, rationale) == ("low/normal", "ok")


@pytest.mark.parametrize(
    ("text", "reason"),
    [
        ('I pick low/normal because {"cell": "low/normal", "rationale": "ok"}', "not a JSON object"),
        ('{"cell": "low/normal", "rationale": ', "not a JSON object"),
        (
            '```json\n{"cell": "low/normal", "rationale": "a"}\n```\n'
            '```json\n{"cell": "empty/normal", "rationale": "b"}\n```',
            "exactly one JSON object",
        ),
        ('{"cell": "low/normal"}', 'must be exactly {"cell"'),
        ('{"cell": "low/normal", "rationale": "ok", "eps": 0.1}', 'must be exactly {"cell"'),
        ('{"cell": 3, "rationale": "ok"}', "must be strings"),
        ('{"cell": "crowded/normal", "rationale": "ok"}', "crowded"),
        ('["low/normal"]', 'must be exactly {"cell"'),
    ],
)
def test_anything_else_is_an_error_the_agent_can_act_on(text, reason):
    with pytest.raises(DecodeError, match=reason.replace("{", r"\{").replace("(", r"\(")):
        decode_curriculum(text)
