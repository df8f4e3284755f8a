"""Server-rendered pages: run list with the new-run form, and the run page with its review panel."""

from __future__ import annotations

from fastapi import APIRouter, Request
from fastapi.responses import HTMLResponse, RedirectResponse
from pydantic import ValidationError
from sqlmodel import select

from learningflow import workflow
from learningflow.api.deps import DispatcherDep, SessionDep
from learningflow.api.templating import templates
from learningflow.api.views import decision_view, decisions, latest_proposal, proposal_view, run_view
from learningflow.schemas import RunCreate
from learningflow.sim.scenarios import SCENARIOS
from learningflow.store.models import Run

router = APIRouter(include_in_schema=False)

FORM_FIELDS = ("name", "scenario", "total_episodes", "stage_episodes", "approval_mode", "seed")


def _index(request: Request, session, form: dict | None = None, errors: dict | None = None, status: int = 200):
    runs = [run_view(r) for r in session.exec(select(Run).order_by(Run.id.desc())).all()]
    return templates.TemplateResponse(
        request,
        "index.html",
        {"runs": runs, "scenarios": list(SCENARIOS), "form": form or RunCreate().model_dump(), "errors": errors or {}},
        status_code=status,
    )


@router.get("/", response_class=HTMLResponse)
def index(request: Request, session: SessionDep):
    return _index(request, session)


@router.post("/runs", response_class=HTMLResponse)
async def create_run_form(request: Request, session: SessionDep, dispatcher: DispatcherDep):
    raw = await request.form()
    form = {k: raw.get(k, "") for k in FORM_FIELDS}
    data = {k: v for k, v in form.items() if v != ""}
    try:
        payload = RunCreate.model_validate(data)
    except ValidationError as exc:
        errors = {}
        for err in exc.errors():
            field = str(err["loc"][0]) if err["loc"] else "form"
            errors.setdefault(field, err["msg"].removeprefix("Value error, "))
        return _index(request, session, form=form, errors=errors, status=422)
    run = workflow.create_run(payload, dispatcher)
    return RedirectResponse(f"/runs/{run.id}", status_code=303)


@router.get("/runs/{run_id}", response_class=HTMLResponse)
def run_page(run_id: int, request: Request, session: SessionDep):
    run = workflow.get_run(session, run_id)
    proposal = latest_proposal(session, run_id)
    return templates.TemplateResponse(
        request,
        "run.html",
        {
            "run": run_view(run),
            "proposal": proposal_view(proposal) if proposal else None,
            "decisions": [decision_view(d) for d in decisions(session, run_id)],
        },
    )
