"""Where a run's follow-up work goes: a Celery queue in production, a local queue in `train` and tests."""

from __future__ import annotations

from typing import Protocol


class Dispatcher(Protocol):
    """Receives work only after the transaction that made it due has committed."""

    def plan(self, run_id: int, delay_s: float = 0.0) -> None: ...

    def train(self, run_id: int, stage_index: int) -> None: ...
