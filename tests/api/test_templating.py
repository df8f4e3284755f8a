"""The review page's reading of a stored rehearsal: each cell's part as training draws it."""

from __future__ import annotations

import pytest
from learningflow.api.templating import rehearsal_shares


def test_weighted_rehearsal_shares_are_the_drawing_probabilities():
    stored = {"cells": ["low/random", "high/random"], "share": 0.5, "weights": [1.0, 3.0]}
    assert rehearsal_shares(stored) == [("low/random", pytest.approx(0.25)), ("high/random", pytest.approx(0.75))]


def test_uniform_rehearsal_has_no_parts_to_show():
    assert rehearsal_shares({"cells": ["low/random", "high/random"], "share": 0.2}) == [
        ("low/random", None),
        ("high/random", None),
    ]
