"""Realistic reward programs (hand-written and in the styles models produce) pass the checks."""

from __future__ import annotations

from pathlib import Path

import pytest
from learningflow.reward import check_reward, compile_reward
from learningflow.sim.reward_state import RewardState
from learningflow.sim.scenarios import default_reward_code

# The corpus files plus the shipped default reward, read from the package rather than copied.
BENIGN = {p.stem: p.read_text() for p in sorted((Path(__file__).parent / "benign").glob("*.py"))}
BENIGN["default_merging"] = default_reward_code("merging")


@pytest.mark.parametrize("name", sorted(BENIGN))
def test_benign_program_is_accepted(name: str, states: list[RewardState]) -> None:
    report = check_reward(BENIGN[name], "merging", states)
    assert report.ok, report.errors
    assert report.component_ranges


@pytest.mark.parametrize("name", sorted(BENIGN))
def test_benign_program_matches_plain_python(name: str, states: list[RewardState]) -> None:
    """The sandbox changes nothing about the numbers a correct program computes."""
    import math

    import numpy as np

    code = BENIGN[name]
    namespace: dict[str, object] = {"math": math, "np": np}
    exec(compile(code, f"<{name}>", "exec"), namespace)
    plain = namespace["reward"]
    program = compile_reward(code)
    for s in states:
        total, components = program(s)
        expected_total, expected = plain(s)  # type: ignore[operator]
        assert total == pytest.approx(float(expected_total))
        assert components == pytest.approx({k: float(v) for k, v in expected.items()})
