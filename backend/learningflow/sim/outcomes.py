"""The three ways an episode ends (the paper's S / C / TO), in the order every table and chart shows them."""

from __future__ import annotations

from enum import StrEnum


class Outcome(StrEnum):
    success = "success"  # the target was reached
    collision = "collision"  # with a vehicle, or off the road
    timeout = "timeout"  # the step budget ran out first


OUTCOMES: tuple[str, ...] = tuple(o.value for o in Outcome)
