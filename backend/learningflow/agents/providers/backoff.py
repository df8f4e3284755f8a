"""Capped exponential backoff with jitter, the delay between retried attempts."""

from __future__ import annotations

import random


def backoff_delay(
    retry: int,
    *,
    initial_s: float,
    max_s: float,
    retry_after_s: float | None = None,
    rng: random.Random | None = None,
) -> float:
    """Seconds to wait before retry number `retry` (1 = first retry).

    initial * 2**(retry-1), capped at max_s, scaled by a random factor in [0.5, 1] so that
    many workers hit by the same outage do not retry in lockstep. A server's Retry-After is
    honoured up to max_s.
    """
    base = min(max_s, initial_s * 2 ** (retry - 1))
    delay = base * (0.5 + 0.5 * (rng or random).random())
    if retry_after_s is not None and retry_after_s > 0:
        delay = max(delay, min(retry_after_s, max_s))
    return delay
