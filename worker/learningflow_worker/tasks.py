"""The `plan` and `train` tasks; neither waits for a person."""

from __future__ import annotations

from learningflow import workflow
from sqlalchemy.exc import OperationalError

from learningflow_worker.app import celery_app
from learningflow_worker.dispatch import CeleryDispatcher

# The database briefly away: retry with exponential backoff (2, 4, 8 ... 60 s); stages are idempotent.
RETRY = {"autoretry_for": (OperationalError,), "retry_backoff": 2, "retry_backoff_max": 60, "max_retries": 12}


@celery_app.task(name="learningflow.plan", **RETRY)
def plan(run_id: int) -> None:
    workflow.plan(run_id, CeleryDispatcher())


@celery_app.task(name="learningflow.train", **RETRY)
def train(run_id: int, stage_index: int) -> None:
    workflow.run_stage(run_id, stage_index, CeleryDispatcher())
