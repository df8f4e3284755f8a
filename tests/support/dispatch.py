"""A Dispatcher that records the follow-up work instead of sending it to Celery (in-process tests)."""

from __future__ import annotations


class RecordingDispatcher:
    """The runs package's Dispatcher protocol as a list of what would have been sent."""

    def __init__(self) -> None:
        self.sent: list[tuple] = []

    def plan(self, run_id: int, delay_s: float = 0.0) -> None:
        self.sent.append(("plan", run_id) if not delay_s else ("plan", run_id, delay_s))

    def train(self, run_id: int, stage_index: int) -> None:
        self.sent.append(("train", run_id, stage_index))
