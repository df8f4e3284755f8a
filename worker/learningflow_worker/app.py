"""The worker's Celery app: the core's app (`learningflow.queue`) with this package's tasks on it."""

from __future__ import annotations

from celery.signals import worker_ready
from learningflow.experiments.lifecycle import evaluate_due
from learningflow.leases import Sweeper
from learningflow.queue import CeleryDispatcher, get_celery
from learningflow.reward.check import dry_run_pool

celery_app = get_celery()
celery_app.conf.include = ["learningflow_worker.tasks"]


@worker_ready.connect
def _start_recovery_sweep(**_kwargs) -> None:
    """Requeue stages whose worker died (SIGKILL, lost machine) now and every half lease, and evaluate experiment
    runs whose evaluation was never queued (the worker died between the last stage and the fan-out)."""
    Sweeper(CeleryDispatcher(), also=(evaluate_due,)).start()


@worker_ready.connect
def _warm_dry_runs(**_kwargs) -> None:
    """Start the warm dry-run children (reward checks of the planning rounds) before the first round asks."""
    dry_run_pool().fill()
