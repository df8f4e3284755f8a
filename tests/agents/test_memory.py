"""Run memory as data: per-stage statistics, including each component's correlation with success (the
Eureka-style feedback both teams read), and its place in the reward reflection."""

from __future__ import annotations

from dataclasses import asdict

import numpy as np
import pytest
from learningflow.agents.memory import correlation_with, summarize_stage
from learningflow.agents.prompts import render


def _episode(outcome: str, **components: float) -> dict:
    return {"outcome": outcome, "ret": sum(components.values()), "components": components, "cell": "low/normal"}


def test_correlation_with_success_is_the_point_biserial_correlation():
    # success 1, 1, 0, 0 against progress 4, 3, 1, 0: mean x 2, x - mean = 2, 1, -1, -2; y - mean = +-.5
    # cov = (1 + .5 + .5 + 1) / 4 = .75; sd_x = sqrt(10 / 4); sd_y = .5 -> r = .75 / (sqrt(2.5) * .5)
    r = correlation_with([True, True, False, False], [4.0, 3.0, 1.0, 0.0])
    assert r == pytest.approx(0.75 / (np.sqrt(2.5) * 0.5))
    assert correlation_with([True, False], [-10.0, 0.0]) == pytest.approx(-1.0)
    assert correlation_with([True, True, True], [1.0, 2.0, 3.0]) is None  # every episode succeeded
    assert correlation_with([True, False], [5.0, 5.0]) is None  # the term never changed
    assert correlation_with([True], [1.0]) is None


def test_a_stage_summary_carries_the_correlations_and_the_reflection_shows_them():
    episodes = [
        _episode("success", progress=7.0, collision=0.0),
        _episode("collision", progress=2.0, collision=-10.0),
        _episode("success", progress=6.0, collision=0.0),
        _episode("timeout", progress=1.0, collision=0.0),
    ]
    stage = summarize_stage(0, "low/normal", episodes, "abc")
    # collision: x - mean = 2.5, -7.5, 2.5, 2.5 against y - mean = .5, -.5, .5, -.5: cov = 2.5 / 4,
    # sd_x = sqrt(75 / 4), sd_y = .5 -> r = .625 / (sqrt(18.75) * .5) = 1 / sqrt(3)
    assert stage.success_correlation["collision"] == pytest.approx(1 / np.sqrt(3))
    assert stage.success_correlation["progress"] > 0.9  # progress tracks success here
    context = {"reward_versions": [], "reward_version_count": 0, "preferences": [], "preference_tags": {}}
    text = render("reward_reflection.j2", stages=[asdict(stage)], **context)
    assert "collision: -10.0 / -2.5 / 0.0, trend" in text and "correlation with success 0.58" in text
