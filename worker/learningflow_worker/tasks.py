"""The `plan` and `train` tasks and the evaluation fan-out; none waits for a person."""

from __future__ import annotations

from dataclasses import asdict

from celery.utils.log import get_task_logger
from learningflow import evaluations, runs
from learningflow.experiments import lifecycle as experiment_lifecycle
from learningflow.queue import CeleryDispatcher, fan_out_evaluation
from learningflow.reports import replay
from learningflow.rl import evaluation as rl_evaluation
from sqlalchemy.exc import OperationalError

from learningflow_worker.app import celery_app

log = get_task_logger(__name__)  # shows in the worker log
REPLAY_SEED = 0  # the sampled replay of every stage starts from the same traffic, so stages compare

# The database briefly away: retry with exponential backoff (2, 4, 8 ... 60 s); stages are idempotent.
RETRY = {"autoretry_for": (OperationalError,), "retry_backoff": 2, "retry_backoff_max": 60, "max_retries": 12}


@celery_app.task(name="learningflow.plan", **RETRY)
def plan(run_id: int) -> None:
    runs.plan(run_id, CeleryDispatcher())


@celery_app.task(name="learningflow.train", **RETRY)
def train(run_id: int, stage_index: int) -> None:
    runs.run_stage(run_id, stage_index, CeleryDispatcher())
    if runs.stage_done(run_id, stage_index):
        celery_app.send_task("learningflow.record_replay", args=[run_id, stage_index])
        experiment_lifecycle.evaluate_due(run_id)  # the last stage of an experiment's run: evaluate it


@celery_app.task(name="learningflow.record_replay")
def record_replay(run_id: int, stage_index: int) -> None:
    """Sample one episode of the stage's new policy for the bird's-eye replay (best effort: never fails a run)."""
    try:
        replay.store_replay(run_id, stage_index, seed=REPLAY_SEED)
    except Exception:
        log.exception("could not record the replay of run %s stage %s", run_id, stage_index)


@celery_app.task(name="learningflow.evaluate_cell", ignore_result=False)
def evaluate_cell(job: dict) -> dict:
    """One (scenario, density) cell of the S/C/TO matrix; any worker may take it."""
    return asdict(rl_evaluation.evaluate_cell(**job))


@celery_app.task(name="learningflow.validation_done", **RETRY)
def validation_done(cells: list[dict], plan: dict) -> None:
    """The validation cells are in: store them, choose each budget's checkpoint, fan out its evaluation."""
    validated = evaluations.EvaluationPlan(**plan)
    evaluations.record_validation(validated.run_id, validated.validation, cells)
    fan_out_evaluation(evaluations.complete(validated))


@celery_app.task(name="learningflow.store_evaluation", **RETRY)
def store_evaluation(cells: list[dict], run_id: int, previous_state: str, targets: list[dict] | str) -> None:
    evaluations.finish(run_id, previous_state, targets, cells)


@celery_app.task(name="learningflow.evaluation_failed", **RETRY)
def evaluation_failed(request, exc, traceback, run_id: int, previous_state: str) -> None:
    evaluations.fail(run_id, previous_state, f"{type(exc).__name__}: {exc}")
