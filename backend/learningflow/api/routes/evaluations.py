"""Evaluate a run's final policy (its selection rule over its checkpoints) as the paper's S/C/TO matrix, one worker
task per cell."""

from __future__ import annotations

from fastapi import APIRouter, HTTPException
from sqlmodel import select

from learningflow import evaluations, runs
from learningflow.api.deps import SessionDep
from learningflow.queue import fan_out_evaluation
from learningflow.schemas import EvaluationRequest, EvaluationStarted, EvaluationView
from learningflow.store.models import Evaluation

router = APIRouter(prefix="/api/runs", tags=["evaluations"])


@router.post("/{run_id}/evaluations", status_code=202, response_model=EvaluationStarted)
def start_evaluation(run_id: int, body: EvaluationRequest) -> dict:
    plan = evaluations.start(run_id, body.episodes_per_cell, body.scenarios)
    try:
        fan_out_evaluation(plan)
    except Exception as exc:  # broker away: put the run back with the reason instead of leaving it evaluating
        evaluations.fail(run_id, plan.previous_state, f"could not queue the evaluation: {exc}")
        raise HTTPException(503, f"could not queue the evaluation, try again when the broker answers: {exc}") from None
    cells = len(plan.jobs) or len(plan.validation)  # the validation runs first when the run's rule compares checkpoints
    return {"run_id": run_id, "state": "evaluating", "cells": cells, "checkpoint": plan.checkpoint}


@router.get("/{run_id}/evaluations", response_model=list[EvaluationView])
def list_evaluations(run_id: int, session: SessionDep) -> list[dict]:
    runs.get_run(session, run_id)
    rows = session.exec(select(Evaluation).where(Evaluation.run_id == run_id).order_by(Evaluation.id)).all()
    return [r.model_dump() for r in rows]
