"""Fixtures for the sandbox tests: synthetic states and the scenario's own manual reward."""

from __future__ import annotations

import pytest
from learningflow.sim.reward_state import RewardState

from tests.reward.states import BASE, synthetic_states


@pytest.fixture(scope="session")
def states() -> list[RewardState]:
    return synthetic_states()


@pytest.fixture
def state() -> RewardState:
    return BASE
