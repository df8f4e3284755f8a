"""Send follow-up work to the Celery queue by task name (usable from the web app too)."""

from __future__ import annotations

from learningflow_worker.app import celery_app


class CeleryDispatcher:
    def plan(self, run_id: int) -> None:
        celery_app.send_task("learningflow.plan", args=[run_id])

    def train(self, run_id: int, stage_index: int) -> None:
        celery_app.send_task("learningflow.train", args=[run_id, stage_index])
