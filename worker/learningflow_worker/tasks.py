"""The `plan` and `train` tasks; neither waits for a person."""

from __future__ import annotations

from learningflow import workflow

from learningflow_worker.app import celery_app
from learningflow_worker.dispatch import CeleryDispatcher


@celery_app.task(name="learningflow.plan")
def plan(run_id: int) -> None:
    workflow.plan(run_id, CeleryDispatcher())


@celery_app.task(name="learningflow.train")
def train(run_id: int, stage_index: int) -> None:
    workflow.run_stage(run_id, stage_index, CeleryDispatcher())
