"""Chart series (binned on the server) and report exports of a run: HTML (self-contained), Markdown, JSON, PDF."""

from __future__ import annotations

from fastapi import APIRouter, Query
from fastapi.responses import HTMLResponse, JSONResponse, PlainTextResponse, Response

from learningflow import workflow
from learningflow.api.deps import SessionDep
from learningflow.reports import export
from learningflow.reports.series import MAX_POINTS, run_series

router = APIRouter(tags=["reports"])


@router.get("/api/runs/{run_id}/series")
def series(run_id: int, session: SessionDep, max_points: int = Query(MAX_POINTS, ge=10, le=20_000)) -> dict:
    workflow.get_run(session, run_id)
    return run_series(session, run_id, max_points)


def _name(run_id: int, ext: str) -> dict:
    return {"Content-Disposition": f'attachment; filename="learningflow-run-{run_id}.{ext}"'}


@router.get("/runs/{run_id}/report.json")
def report_json(run_id: int, session: SessionDep) -> JSONResponse:
    return JSONResponse(export.report_data(session, run_id), headers=_name(run_id, "json"))


@router.get(
    "/runs/{run_id}/report.md", response_class=PlainTextResponse, responses={200: {"content": {"text/markdown": {}}}}
)
def report_md(run_id: int, session: SessionDep) -> PlainTextResponse:
    text = export.to_markdown(export.report_data(session, run_id))
    return PlainTextResponse(text, media_type="text/markdown; charset=utf-8", headers=_name(run_id, "md"))


@router.get("/runs/{run_id}/report.html", response_class=HTMLResponse)
def report_html(run_id: int, session: SessionDep) -> HTMLResponse:
    return HTMLResponse(export.to_html(export.report_data(session, run_id)), headers=_name(run_id, "html"))


@router.get("/runs/{run_id}/report.pdf", response_class=Response, responses={200: {"content": {"application/pdf": {}}}})
def report_pdf(run_id: int, session: SessionDep) -> Response:
    pdf = export.to_pdf(export.to_html(export.report_data(session, run_id)))
    return Response(pdf, media_type="application/pdf", headers=_name(run_id, "pdf"))
