"""Capped exponential backoff with jitter."""

from __future__ import annotations

import random

from learningflow.agents.providers.backoff import backoff_delay


def test_grows_exponentially_then_caps_with_jitter_in_upper_half():
    rng = random.Random(0)
    for retry, base in [(1, 1.0), (2, 2.0), (3, 4.0), (4, 8.0), (5, 10.0), (9, 10.0)]:
        delays = [backoff_delay(retry, initial_s=1.0, max_s=10.0, rng=rng) for _ in range(200)]
        assert all(0.5 * base <= d <= base for d in delays)
        assert max(delays) - min(delays) > 0.1 * base  # jittered, not lockstep


def test_retry_after_is_honoured_up_to_the_cap():
    assert backoff_delay(1, initial_s=0.1, max_s=5.0, retry_after_s=3.0) == 3.0
    assert backoff_delay(1, initial_s=0.1, max_s=5.0, retry_after_s=60.0) == 5.0
