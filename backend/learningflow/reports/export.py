"""Run reports: one data dict (configuration, curves, proposals, decisions, reward versions, audit, evaluation)
rendered as JSON, Markdown, a self-contained HTML file (plotly inline, works offline) or a PDF (headless Chromium).
The renderers take the template too: a comparison (`reports.compare`) goes through the same ones."""

from __future__ import annotations

import re
import shutil
import subprocess
import tempfile
from functools import lru_cache
from pathlib import Path

from jinja2 import Environment, FileSystemLoader, StrictUndefined, select_autoescape
from markdown_it import MarkdownIt
from markupsafe import Markup
from sqlalchemy import case, func
from sqlmodel import Session, select

from learningflow import __version__, runs
from learningflow.experiments.results import trained_with
from learningflow.reports.series import run_series
from learningflow.reports.views import (
    agent_call_view,
    audit_trail,
    evaluation_view,
    proposal_view,
    proposals,
    run_agent_calls,
    run_view,
)
from learningflow.settings import get_settings
from learningflow.sim.outcomes import OUTCOMES
from learningflow.store.models import Decision, Episode, Stage

REPORT_POINTS = 800  # bins per curve in a report
PDF_TIMEOUT_S = 60.0
_markdown = MarkdownIt("commonmark", {"html": False})


class ExportError(runs.WorkflowError):
    status_code = 503


def report_data(session: Session, run_id: int, points: int = REPORT_POINTS) -> dict:
    """Everything a report shows, as plain JSON types; the curves in at most `points` bins."""
    run = runs.get_run(session, run_id)
    decided = {d.proposal_id: d for d in session.exec(select(Decision).where(Decision.run_id == run_id)).all()}
    props = []
    for p in proposals(session, run_id):
        view = proposal_view(p, run)
        d = decided.get(p.id)
        view["decision"] = (
            {"action": d.action, "actor": d.actor, "comment": d.comment, "code_hash": d.code_hash, "diff": d.diff}
            if d
            else None
        )
        props.append(view)
    stages = session.exec(select(Stage).where(Stage.run_id == run_id).order_by(Stage.index)).all()
    versions, stage_rows = [], []
    outcomes = _stage_outcomes(session, run_id)
    cells = {p["id"]: p["curriculum_cell"] for p in props}
    for st in stages:
        d = decided.get(st.proposal_id)
        if d is not None and (not versions or versions[-1]["code_hash"] != d.code_hash):  # a new program only
            versions.append({"stage_index": st.index, "code_hash": d.code_hash, "code": d.final_code, "by": d.actor})
        stage_rows.append(
            {
                "stage_index": st.index,
                "state": st.state,
                "cell": cells.get(st.proposal_id, ""),
                "code_hash": d.code_hash if d else "",
                **outcomes.get(
                    st.index, {"episodes": 0, "success": None, "collision": None, "timeout": None, "ret": None}
                ),
            }
        )
    series = run_series(session, run_id, points)
    calls = [agent_call_view(c) for c in run_agent_calls(session, run_id)]
    return {
        "generator": f"LearningFlow Studio {__version__}",
        "run": run_view(run),
        "series": series,
        "training_outcomes": _recent_outcomes(series, 100),
        "evaluation": evaluation_view(session, run_id),
        "stages": stage_rows,
        "proposals": props,
        "reward_versions": versions,
        "audit": audit_trail(session, run_id),
        "agent_calls": calls,
        "agent_totals": {
            "calls": len(calls),
            "tokens": sum(c["tokens"] for c in calls),
            "cost_usd": round(sum(c["cost_usd"] for c in calls), 6),
        },
    }


def _stage_outcomes(session: Session, run_id: int) -> dict[int, dict]:
    """Episodes, S/C/TO % and mean return of every stage."""
    ep = Episode.__table__.c
    sums = [func.sum(case((ep.outcome == o, 1), else_=0)) for o in OUTCOMES]
    rows = session.connection().execute(
        select(ep.stage_index, func.count(), *sums, func.avg(ep.ret))
        .where(ep.run_id == run_id)
        .group_by(ep.stage_index)
    )
    return {
        r[0]: {
            "episodes": r[1],
            **{o: round(100 * r[2 + i] / r[1], 1) for i, o in enumerate(OUTCOMES)},
            "ret": round(r[5], 3),
        }
        for r in rows
    }


def _recent_outcomes(series: dict, n: int) -> dict | None:
    """S/C/TO % of (about) the last n training episodes, from the last bins."""
    count, totals = 0, {"success": 0, "collision": 0, "timeout": 0}
    for i in range(len(series["bin"]) - 1, -1, -1):
        if count >= n:
            break
        count += series["count"][i]
        for o in totals:
            totals[o] += series[o][i]
    if not count:
        return None
    return {"episodes": count, **{o: round(100 * v / count, 1) for o, v in totals.items()}}


def md_text(text: object) -> str:
    """Text for a Markdown report: `<`, `>` and `&` as entities, so a viewer that renders HTML shows a run
    name, a comment or an agent's analysis as text and runs nothing; Markdown syntax still reads."""
    return str(text or "").replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")


def md_cell(text: object) -> str:
    """`md_text` on one line for a table cell: a `|` cannot end the cell."""
    return md_text(text).replace("|", "\\|").replace("\r", " ").replace("\n", " ")


def fence(text: object, info: str = "") -> str:
    """A fenced code block whose fence is longer than any backtick run inside, so code cannot close it."""
    body = str(text or "")
    ticks = "`" * max(3, 1 + max((len(run) for run in re.findall(r"`+", body)), default=0))
    return f"{ticks}{info}\n{body}\n{ticks}"


@lru_cache
def _env() -> Environment:
    env = Environment(
        loader=FileSystemLoader(get_settings().frontend_dir / "templates"),
        autoescape=select_autoescape(["html"]),
        undefined=StrictUndefined,
    )
    env.filters["markdown"] = lambda text: Markup(_markdown.render(text or ""))
    env.filters.update(md_text=md_text, md_cell=md_cell, fence=fence, trained_with=trained_with)
    return env


def _asset(path: Path) -> Markup:
    # Inline <script> content: only a literal "</script" could end it early.
    return Markup(path.read_text(encoding="utf-8").replace("</script", "<\\/script"))


def to_html(data: dict, template: str = "report.html") -> str:
    """A single HTML file: plotly, the chart code, styles and data inline; opens offline."""
    static = get_settings().frontend_dir / "static"
    return (
        _env()
        .get_template(template)
        .render(
            data=data,
            plotly_js=_asset(static / "build" / "plotly-basic.min.js"),
            charts_js=_asset(static / "js" / "charts.js"),
            css=Markup((static / "css" / "app.css").read_text(encoding="utf-8")),
        )
    )


def to_markdown(data: dict, template: str = "report.md.j2") -> str:
    return _env().get_template(template).render(data=data)


def chromium() -> str:
    for name in ("chromium", "chromium-browser", "google-chrome"):
        if found := shutil.which(name):
            return found
    raise ExportError("PDF export needs Chromium on the server: install Debian's `chromium` package")


def to_pdf(html: str) -> bytes:
    """Print the HTML report with headless Chromium (charts rendered before printing)."""
    with tempfile.TemporaryDirectory(prefix="lf-report-") as tmp:
        src, out = Path(tmp) / "report.html", Path(tmp) / "report.pdf"
        src.write_text(html, encoding="utf-8")
        cmd = [
            chromium(),
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--no-first-run",
            "--disable-background-networking",
            f"--user-data-dir={tmp}/profile",
            "--run-all-compositor-stages-before-draw",
            "--virtual-time-budget=15000",
            "--no-pdf-header-footer",
            f"--print-to-pdf={out}",
            src.as_uri(),
        ]
        try:
            subprocess.run(cmd, capture_output=True, timeout=PDF_TIMEOUT_S, check=False)
        except subprocess.TimeoutExpired:
            raise ExportError(f"Chromium did not print the report within {PDF_TIMEOUT_S:.0f} s") from None
        if not out.exists() or out.stat().st_size == 0:
            raise ExportError("Chromium did not produce a PDF; check that `chromium --headless` runs on the server")
        return out.read_bytes()
