"""Server-rendered experiment pages: the list with the new-experiment form, one experiment's page, and its
results panel alone (the live page swaps it in as evaluations arrive)."""

from __future__ import annotations

import json

from fastapi import APIRouter, Request
from fastapi.responses import HTMLResponse, RedirectResponse
from pydantic import ValidationError
from sqlmodel import Session, col, func, select

from learningflow.api.deps import ActorDep, DispatcherDep, SessionDep
from learningflow.api.templating import templates
from learningflow.experiments.lifecycle import create_experiment
from learningflow.reports import experiment as report
from learningflow.rl.presets import GRID_PRESETS, PRESETS
from learningflow.rl.settings import ALGORITHMS
from learningflow.schemas import ExperimentCreate
from learningflow.sim.scenarios import SCENARIOS
from learningflow.store.models import Run, RunEvent

router = APIRouter(include_in_schema=False)

LIST_FIELDS = ("scenarios", "methods", "algorithms")  # checkboxes; none ticked: the preset's lists
TEXT_FIELDS = (
    "name",
    "preset",
    "seeds",
    "total_episodes",
    "stage_episodes",
    "reward_interval",
    "eval_episodes",
    "eval_seed",
    "review",
)


def _defaults() -> dict:
    spec = ExperimentCreate.model_fields
    form = {name: spec[name].default for name in TEXT_FIELDS}
    form.update(preset="", seeds="0, 1, 2", **{name: [] for name in LIST_FIELDS})
    return form


def _list_page(request: Request, session: Session, form: dict | None = None, errors: dict | None = None, status=200):
    return templates.TemplateResponse(
        request,
        "experiments.html",
        {
            "experiments": report.list_experiments(session),
            "presets": {name: p.label for name, p in GRID_PRESETS.items()},
            "choices": {
                "scenarios": {s: s for s in SCENARIOS},
                "methods": {name: p.label for name, p in PRESETS.items()},
                "algorithms": {a: a.upper() for a in ALGORITHMS},
            },
            "form": form or _defaults(),
            "errors": errors or {},
        },
        status_code=status,
    )


@router.get("/experiments", response_class=HTMLResponse)
def experiments_page(request: Request, session: SessionDep):
    return _list_page(request, session)


def parse_seeds(text: str) -> list[int]:
    """'0, 1, 2' or '0 1 2' -> [0, 1, 2]; a word that is not a whole number is a ValueError naming it."""
    words = text.replace(",", " ").split()
    bad = [w for w in words if not w.isdigit()]
    if bad:
        raise ValueError(f"seeds are whole numbers separated by commas; not a seed: {', '.join(bad)}")
    return [int(w) for w in words]


@router.post("/experiments", response_class=HTMLResponse)
async def create_experiment_form(request: Request, session: SessionDep, actor: ActorDep, dispatcher: DispatcherDep):
    raw = await request.form()
    form = {k: str(raw.get(k, "")) for k in TEXT_FIELDS} | {k: [str(v) for v in raw.getlist(k)] for k in LIST_FIELDS}
    body: dict = {k: v for k, v in form.items() if v not in ("", [])}
    try:
        body["seeds"] = parse_seeds(form["seeds"])
    except ValueError as exc:
        return _list_page(request, session, form, {"seeds": str(exc)}, status=422)
    try:
        spec = ExperimentCreate.model_validate(body)
    except ValidationError as exc:
        errors = {}
        for err in exc.errors():
            field = str(err["loc"][0]) if err["loc"] else "form"
            errors.setdefault(field, err["msg"].removeprefix("Value error, "))
        return _list_page(request, session, form, errors, status=422)
    experiment = create_experiment(spec, actor, dispatcher)
    return RedirectResponse(f"/experiments/{experiment.id}", status_code=303)


@router.get("/experiments/{experiment_id}", response_class=HTMLResponse)
def experiment_page(experiment_id: int, request: Request, session: SessionDep):
    ids = select(Run.id).where(Run.experiment_id == experiment_id)
    after = session.exec(select(func.max(RunEvent.id)).where(col(RunEvent.run_id).in_(ids))).one() or 0
    data = report.experiment_data(session, experiment_id)  # read after the event id: only ever newer
    return templates.TemplateResponse(
        request,
        "experiment.html",
        {"data": data, "after": after, "curves_json": json.dumps(data["curves"])},
    )


@router.get("/experiments/{experiment_id}/results", response_class=HTMLResponse)
def results_panel(experiment_id: int, request: Request, session: SessionDep):
    """The tables alone; the curves come with them as JSON (data-curves) for the page to redraw."""
    data = report.experiment_data(session, experiment_id)
    return templates.TemplateResponse(
        request, "_experiment_results.html", {"data": data, "curves_json": json.dumps(data["curves"])}
    )
