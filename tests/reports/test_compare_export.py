"""Comparison exports over the in-process app and a real SQLite database: JSON, Markdown, HTML, PDF of two runs,
an unknown run, an empty or too large selection, and the export links of the compare page."""

from __future__ import annotations

import random
import re

import pytest
from fastapi.testclient import TestClient
from learningflow.store.db import session_scope
from learningflow.store.models import Decision, Episode, Evaluation, Proposal, Run, Stage, User
from sqlalchemy import insert
from sqlmodel import select

REWARD = "def reward(state):\n    return state['v'], {'speed': state['v']}\n"


def _episodes(run_id: int, n: int, stage_episodes: int, seed: int) -> list[dict]:
    rng = random.Random(seed)
    return [
        dict(
            run_id=run_id,
            stage_index=i // stage_episodes,
            index=i,
            outcome=rng.choice(("success", "collision", "timeout")),
            ret=rng.gauss(0, 1),
            components={"speed": rng.random()},
            length=10,
            cell="empty/normal",
            eps_pick=False,
            timestep=10 * i,
            wall_time=0.1,
        )  # fmt: skip
        for i in range(n)
    ]


@pytest.fixture
def stored(data_dir) -> dict:
    """Two finished runs: `alpha` (reviewed proposal, trained stage, stored evaluation) and `beta` (episodes only)."""
    from learningflow.auth.service import create_token, create_user

    with session_scope() as session:
        alpha = Run(name="alpha", scenario="merging", method="learningflow", algorithm="ppo", total_episodes=12,
                    stage_episodes=6, state="done", episodes_done=12, stages_done=2)  # fmt: skip
        beta = Run(name="beta", scenario="overtaking", method="vanilla", algorithm="a2c", total_episodes=6,
                   stage_episodes=6, state="done", episodes_done=6, stages_done=1)  # fmt: skip
        session.add_all([alpha, beta])
        session.flush()
        texts = {"curriculum_analysis": "start easy", "curriculum_rationale": "easy", "reward_analysis": "speed"}
        proposal = Proposal(
            run_id=alpha.id, stage_index=0, status="approved", team_label="Rule-based team (no LLM)",
            curriculum_cell="empty/normal", reward_code=REWARD, **texts,
        )  # fmt: skip
        session.add(proposal)
        session.flush()
        decision = Decision(
            run_id=alpha.id, proposal_id=proposal.id, action="approve", actor="reviewer-ann", comment="looks right",
            code_hash="ab" * 32, proposed_code=REWARD, final_code=REWARD,
        )  # fmt: skip
        session.add(decision)
        session.add(Stage(run_id=alpha.id, index=0, proposal_id=proposal.id, state="done", episodes=6))
        cells = [
            {"scenario": "merging", "density": "empty", "episodes": 4, "success": 3, "collision": 1, "timeout": 0},
            {"scenario": "merging", "density": "low", "episodes": 4, "success": 2, "collision": 1, "timeout": 1},
        ]
        session.add(Evaluation(run_id=alpha.id, checkpoint="/data/checkpoints/run1/stage1.zip", algorithm="ppo",
                               episodes_per_cell=4, cells=cells))  # fmt: skip
        session.execute(insert(Episode), _episodes(alpha.id, 12, 6, 1) + _episodes(beta.id, 6, 6, 2))
        user = create_user(session, "viewer-vic", "a long enough password", "viewer")
        token = create_token(session, session.get(User, user.id), "tests")[1]
        ids = {"alpha": alpha.id, "beta": beta.id}
    from learningflow.api.app import create_app

    client = TestClient(create_app(), headers={"Authorization": f"Bearer {token}"})
    return {**ids, "client": client, "query": f"runs={ids['alpha']}&runs={ids['beta']}"}


def test_json_holds_each_runs_report_and_the_side_by_side_evaluation(stored):
    response = stored["client"].get(f"/compare/report.json?{stored['query']}")
    assert response.status_code == 200
    assert response.headers["content-disposition"] == (
        f'attachment; filename="learningflow-compare-{stored["alpha"]}-{stored["beta"]}.json"'
    )
    data = response.json()
    alpha, beta = data["runs"]
    assert [alpha["run"]["name"], beta["run"]["name"]] == ["alpha", "beta"]  # in the order asked
    assert [beta["run"][k] for k in ("method", "algorithm", "scenario")] == ["vanilla", "a2c", "overtaking"]
    assert alpha["series"]["episodes"] == 12 and sum(alpha["series"]["count"]) == 12
    assert sum(beta["series"]["count"]) == 6
    assert alpha["proposals"][0]["decision"]["actor"] == "reviewer-ann"
    assert alpha["reward_versions"][0]["code"] == REWARD and beta["proposals"] == []
    ev = data["evaluation"]
    assert ev["densities"] == ["empty", "low"] and ev["missing"] == [stored["beta"]]
    assert [(r["run_id"], r["scenario"]) for r in ev["rows"]] == [(stored["alpha"], "merging")]
    assert ev["rows"][0]["cells"][0] == {"success": 75.0, "collision": 25.0, "timeout": 0.0}


def test_markdown_lists_runs_evaluation_and_decisions(stored):
    response = stored["client"].get(f"/compare/report.md?{stored['query']}")
    assert response.status_code == 200 and response.headers["content-type"].startswith("text/markdown")
    md = response.text
    assert md.startswith(f"# Comparison report: #{stored['alpha']} alpha vs #{stored['beta']} beta")
    assert re.search(rf"^\| #{stored['beta']} beta \| vanilla \| A2C \| overtaking \| 6 / 6 \|", md, re.M)
    assert re.search(rf"^\| #{stored['alpha']} alpha \| Merging \| 75 \| 25 \| 0 \| 50 \| 25 \| 25 \| PPO", md, re.M)
    assert f"No evaluation stored for #{stored['beta']} beta." in md
    assert "| approve by reviewer-ann | `abababababab` | looks right |" in md
    assert "```python\n" + REWARD in md


def test_html_is_self_contained_with_both_runs(stored):
    response = stored["client"].get(f"/compare/report.html?{stored['query']}")
    assert response.status_code == 200 and "attachment" in response.headers["content-disposition"]
    html = response.text
    assert "<script src" not in html and "<link" not in html  # plotly, chart code and styles are inline
    assert "LFCharts.overlay" in html and "function overlay" in html
    assert html.count('<tr data-run-id="') >= 3  # two configuration rows, one evaluation row
    assert 'id="compare-evaluation"' in html and "reviewer-ann" in html


def test_pdf_is_printed_by_chromium(stored):
    response = stored["client"].get(f"/compare/report.pdf?{stored['query']}")
    assert response.status_code == 200 and response.headers["content-type"] == "application/pdf"
    assert response.content.startswith(b"%PDF") and re.search(rb"/Type\s*/Page(?!s)", response.content)


@pytest.mark.parametrize("fmt", ["json", "md", "html", "pdf"])
def test_unknown_run_is_404_naming_it(stored, fmt):
    response = stored["client"].get(f"/compare/report.{fmt}?runs={stored['alpha']}&runs=999999")
    assert response.status_code == 404
    assert response.json()["detail"].startswith("run 999999 does not exist: remove it from the comparison")


@pytest.mark.parametrize("fmt", ["json", "md", "html", "pdf"])
def test_empty_selection_says_to_pick_runs(stored, fmt):
    response = stored["client"].get(f"/compare/report.{fmt}")
    assert response.status_code == 400 and "pick the runs to compare" in response.json()["detail"]


def test_more_than_eight_runs_is_refused(stored):
    query = "&".join(f"runs={i}" for i in range(1, 10))
    response = stored["client"].get(f"/compare/report.json?{query}")
    assert response.status_code == 400 and "at most 8 runs, 9 were chosen" in response.json()["detail"]


def test_compare_page_links_the_exports_of_the_chosen_runs(stored):
    page = stored["client"].get(f"/compare?{stored['query']}").text
    query = stored["query"].replace("&", "&amp;")
    for fmt in ("html", "md", "json", "pdf"):
        assert f'href="/compare/report.{fmt}?{query}"' in page
    empty = stored["client"].get("/compare").text
    assert "/compare/report." not in empty and "pick at least one run and press Compare" in empty


def test_compare_page_says_what_is_wrong_with_a_selection(stored):
    """Too many runs, or one that is gone: the page (not raw JSON) names the problem and keeps the form."""
    query = "&".join(f"runs={i}" for i in range(1, 10))
    response = stored["client"].get(f"/compare?{query}")
    assert response.status_code == 400 and response.headers["content-type"].startswith("text/html")
    assert "at most 8 runs, 9 were chosen" in response.text and 'id="compare-form"' in response.text
    gone = stored["client"].get(f"/compare?runs={stored['alpha']}&runs=999999")
    assert gone.status_code == 404 and "run 999999 does not exist" in gone.text


def test_a_run_without_curriculum_shows_no_eps_schedule(stored):
    """vanilla trains on random target-mix cells (eps 1): its page, report and series say so, not a schedule."""
    beta, alpha = stored["beta"], stored["alpha"]
    assert "no curriculum: every episode a random target-mix cell" in stored["client"].get(f"/runs/{beta}").text
    assert "no curriculum" in stored["client"].get(f"/runs/{beta}/report.md").text
    assert "eps = max(0.05, 0.3 x 0.8^stage)" in stored["client"].get(f"/runs/{alpha}/report.md").text
    assert set(stored["client"].get(f"/api/runs/{beta}/series").json()["eps"]) == {1.0}


HOSTILE_NAME = "<script>alert('name')</script> | x"
HOSTILE_CODE = "def reward(state):\n    # ```\n    # <img src=x onerror=alert(1)>\n    return 0.0, {}\n"


def test_markdown_reports_carry_no_live_html(stored):
    """Run names, comments, analyses and reward code reach a Markdown viewer that renders HTML as text."""
    from markdown_it import MarkdownIt

    with session_scope() as session:
        run = session.get(Run, stored["alpha"])
        run.name = HOSTILE_NAME
        proposal = session.exec(select(Proposal).where(Proposal.run_id == run.id)).first()
        proposal.curriculum_analysis = "<iframe src=//evil></iframe> **bold stays markdown**"
        proposal.reward_code = HOSTILE_CODE
        decision = session.exec(select(Decision).where(Decision.proposal_id == proposal.id)).first()
        decision.comment, decision.final_code = "<b onmouseover=alert(2)>ok</b>", HOSTILE_CODE
        session.add_all([run, proposal, decision])
    viewer = MarkdownIt("commonmark", {"html": True})  # what a permissive Markdown viewer does
    for url in (f"/runs/{stored['alpha']}/report.md", f"/compare/report.md?{stored['query']}"):
        text = stored["client"].get(url).raise_for_status().text
        rendered = viewer.render(text)
        for tag in ("<script", "<iframe", "<img", "<b "):
            assert tag not in rendered, f"{url}: {tag} rendered as HTML"
        assert "&lt;script&gt;" in rendered or "&amp;lt;script&amp;gt;" in rendered  # shown, as text
        assert "onerror=alert(1)" in rendered  # the reward code is all there, inside its code block
    assert "<strong>bold stays markdown</strong>" in viewer.render(
        stored["client"].get(f"/runs/{stored['alpha']}/report.md").text
    )
