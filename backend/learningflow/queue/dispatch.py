"""Send follow-up work to the Celery queue by task name (usable from the web app too)."""

from __future__ import annotations

import logging
from dataclasses import asdict

from celery import chord, group

from learningflow.evaluations import EvaluationPlan
from learningflow.queue.app import get_celery

log = logging.getLogger(__name__)


class CeleryDispatcher:
    """The decision is already committed when this runs; a broker outage must not turn it into an error.
    What could not be sent is queued again by the workers' recovery sweep (learningflow.leases)."""

    def plan(self, run_id: int, delay_s: float = 0.0) -> None:
        self._send("learningflow.plan", [run_id], countdown=delay_s or None)

    def train(self, run_id: int, stage_index: int) -> None:
        self._send("learningflow.train", [run_id, stage_index])

    @staticmethod
    def _send(name: str, args: list, countdown: float | None = None) -> None:
        try:
            policy = {"max_retries": 2, "interval_start": 0.2}
            get_celery().send_task(name, args=args, countdown=countdown, retry=True, retry_policy=policy)
        except Exception as exc:  # broker down: the sweep requeues it once the broker is back
            log.warning("broker unavailable, %s%s not sent now (the recovery sweep will): %s", name, args, exc)


def fan_out_evaluation(plan: EvaluationPlan) -> None:
    """One task per matrix cell across the workers (a chord): first the validation cells when the run's selection
    rule must compare checkpoints (their chord completes the plan and fans out the rest), then every target's
    cells; the run is put back when all are stored."""
    celery_app = get_celery()
    if plan.validation:
        header = group(celery_app.signature("learningflow.evaluate_cell", args=[job]) for job in plan.validation)
        body = celery_app.signature("learningflow.validation_done", args=[asdict(plan)])
    else:
        header = group(celery_app.signature("learningflow.evaluate_cell", args=[job]) for job in plan.jobs)
        body = celery_app.signature(
            "learningflow.store_evaluation", args=[plan.run_id, plan.previous_state, plan.targets]
        )
    body.on_error(celery_app.signature("learningflow.evaluation_failed", args=[plan.run_id, plan.previous_state]))
    chord(header)(body)
