"""Chart series (binned on the server), episode replays, and report exports of a run or of a comparison of runs:
HTML (self-contained), Markdown, JSON, PDF."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Query
from fastapi.responses import HTMLResponse, JSONResponse, PlainTextResponse, Response
from sqlmodel import select

from learningflow.api.deps import SessionDep
from learningflow.reports import compare, export
from learningflow.reports.series import MAX_POINTS, run_series
from learningflow.runs import get_row, get_run
from learningflow.schemas import ReplayCreate, ReplayDetail, ReplayView, SeriesView
from learningflow.store.models import Replay

router = APIRouter(tags=["reports"])


@router.get("/api/runs/{run_id}/series", response_model=SeriesView)
def series(run_id: int, session: SessionDep, max_points: int = Query(MAX_POINTS, ge=10, le=20_000)) -> dict:
    get_run(session, run_id)
    return run_series(session, run_id, max_points)


def _attachment(filename: str) -> dict:
    return {"Content-Disposition": f'attachment; filename="{filename}"'}


def _name(run_id: int, ext: str) -> dict:
    return _attachment(f"learningflow-run-{run_id}.{ext}")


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


# The compare page's query: ?runs=1&runs=2 (at most compare.MAX_RUNS).
RunsQuery = Annotated[list[int], Query(description="the runs to compare, e.g. ?runs=1&runs=2")]


def _compare_name(runs: list[int], ext: str) -> dict:
    return _attachment(f"learningflow-compare-{'-'.join(map(str, compare.chosen_ids(runs)))}.{ext}")


@router.get("/compare/report.json")
def compare_report_json(session: SessionDep, runs: RunsQuery = []) -> JSONResponse:  # noqa: B006
    return JSONResponse(compare.compare_data(session, runs), headers=_compare_name(runs, "json"))


@router.get("/compare/report.md", response_class=PlainTextResponse, responses={200: {"content": {"text/markdown": {}}}})
def compare_report_md(session: SessionDep, runs: RunsQuery = []) -> PlainTextResponse:  # noqa: B006
    text = compare.to_markdown(compare.compare_data(session, runs))
    return PlainTextResponse(text, media_type="text/markdown; charset=utf-8", headers=_compare_name(runs, "md"))


@router.get("/compare/report.html", response_class=HTMLResponse)
def compare_report_html(session: SessionDep, runs: RunsQuery = []) -> HTMLResponse:  # noqa: B006
    return HTMLResponse(compare.to_html(compare.compare_data(session, runs)), headers=_compare_name(runs, "html"))


@router.get("/compare/report.pdf", response_class=Response, responses={200: {"content": {"application/pdf": {}}}})
def compare_report_pdf(session: SessionDep, runs: RunsQuery = []) -> Response:  # noqa: B006
    pdf = export.to_pdf(compare.to_html(compare.compare_data(session, runs)))
    return Response(pdf, media_type="application/pdf", headers=_compare_name(runs, "pdf"))


def replay_label(r: Replay) -> str:
    """How a recorded episode is named on the page: id, whose policy, cell, seed, outcome, length."""
    who = (
        f"candidate #{r.candidate} of proposal {r.proposal_id}"
        if r.proposal_id is not None
        else f"stage {r.stage_index}"
    )
    return f"#{r.id} · {who} · {r.cell} · seed {r.seed} · {r.outcome} · {r.frames} frames"


def replay_view(r: Replay, with_data: bool = False) -> dict:
    view = {
        "id": r.id,
        "run_id": r.run_id,
        "stage_index": r.stage_index,
        "cell": r.cell,
        "seed": r.seed,
        "outcome": r.outcome,
        "frames": r.frames,
        "proposal_id": r.proposal_id,
        "candidate": r.candidate,
        "label": replay_label(r),
        "created_at": r.created_at.isoformat(),
    }
    return {**view, "data": r.data} if with_data else view


@router.get("/api/runs/{run_id}/replays", response_model=list[ReplayView])
def list_replays(run_id: int, session: SessionDep) -> list[dict]:
    get_run(session, run_id)
    rows = session.exec(select(Replay).where(Replay.run_id == run_id).order_by(Replay.id)).all()
    return [replay_view(r) for r in rows]


@router.post("/api/runs/{run_id}/replays", status_code=201, response_model=ReplayView)
def create_replay(run_id: int, body: ReplayCreate) -> dict:
    """Play one episode of a stage's checkpoint (deterministic policy) and store it for the replay viewer."""
    from learningflow.reports.replay import store_replay

    return replay_view(store_replay(run_id, body.stage_index, body.cell, body.seed, body.proposal_id, body.candidate))


@router.get("/api/replays/{replay_id}", response_model=ReplayDetail)
def read_replay(replay_id: int, session: SessionDep) -> dict:
    replay = get_row(session, Replay, replay_id, "replay")
    return replay_view(replay, with_data=True)


@router.get(
    "/runs/{run_id}/stages/{stage_index}/model.zip",
    response_class=Response,
    responses={200: {"content": {"application/zip": {}}}},
)
def stage_model(run_id: int, stage_index: int, session: SessionDep) -> Response:
    """A stage's trained policy as the SB3 zip that `PPO.load` (or A2C / DQN / SAC) reads, without our state."""
    from learningflow.rl.checkpoint import CheckpointError, read_checkpoint
    from learningflow.runs import Conflict, NotFound
    from learningflow.store.models import Checkpoint

    run = get_run(session, run_id)
    row = session.exec(
        select(Checkpoint).where(Checkpoint.run_id == run_id, Checkpoint.stage_index == stage_index)
    ).first()
    if row is None:
        raise NotFound(f"run {run_id} has no checkpoint of stage {stage_index} (stages done: {run.stages_done})")
    try:
        checkpoint = read_checkpoint(row.path)
    except CheckpointError as exc:
        raise Conflict(str(exc)) from None
    name = f"learningflow-run{run_id}-stage{stage_index}-{checkpoint.state.algorithm}.zip"
    return Response(
        checkpoint.model,
        media_type="application/zip",
        headers={"Content-Disposition": f'attachment; filename="{name}"'},
    )
