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
    choice = decode_curriculum(text)
    assert (choice.cell.key, choice.rationale, choice.rehearsal.cells) == ("low/normal", "ok", ())


def test_a_rehearsal_decodes_without_the_stage_cell_itself():
    text = (
        '{"cell": "low/normal", "rationale": "ok", "rehearse": {"cells": ["high/random", "low/normal"], "share": 0.3}}'
    )
    choice = decode_curriculum(text)
    assert (choice.rehearsal.cells, choice.rehearsal.share) == (("high/random",), 0.3)
    only_itself = '{"cell": "low/normal", "rationale": "ok", "rehearse": {"cells": ["low/normal"], "share": 0.3}}'
    assert decode_curriculum(only_itself).rehearsal.share == 0.0
    weighted = (
        '{"cell": "low/normal", "rationale": "ok", '
        '"rehearse": {"cells": ["low/normal", "high/random", "medium/random"], "share": 0.5, "weights": [1, 3, 1]}}'
    )
    assert decode_curriculum(weighted).rehearsal.weights == (3.0, 1.0)  # the stage cell's weight goes with it
    mismatched = '{"cell": "low/normal", "rationale": "ok", "rehearse": {"cells": ["high/random"], "weights": [1, 2]}}'
    with pytest.raises(DecodeError, match="rehearsal weights need one number per cell: 1 cells, 2 weights"):
        decode_curriculum(mismatched)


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
        ('{"cell": "low/normal", "rationale": "ok", "rehearse": ["high/random"]}', '"rehearse" must be an object'),
        (
            '{"cell": "low/normal", "rationale": "ok", "rehearse": {"cells": ["high/random"], "share": 0.8}}',
            "rehearse: share: Input should be less than or equal to 0.5",
        ),
        (
            '{"cell": "low/normal", "rationale": "ok", "rehearse": {"cells": ["busy/random"], "share": 0.2}}',
            "unknown curriculum cell 'busy/random'",
        ),
        ('{"cell": "low/normal", "rationale": "ok", "rehearse": {"cells": [], "share": 0.2}}', "needs at least one"),
        (
            '{"cell": "low/normal", "rationale": "ok", "rehearse": {"cells": ["high/random"], "weight": 1}}',
            "rehearse: weight: Extra inputs are not permitted",
        ),
    ],
)
def test_anything_else_is_an_error_the_agent_can_act_on(text, reason):
    with pytest.raises(DecodeError, match=reason.replace("{", r"\{").replace("(", r"\(")):
        decode_curriculum(text)
