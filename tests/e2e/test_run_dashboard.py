"""The run page in a real browser against a real worker: approval policy change, pause / resume at the stage
boundary, live charts that miss nothing across a dropped connection, report exports, compare page."""

from __future__ import annotations

import re
import subprocess
import sys
import time
from pathlib import Path

import pytest
from playwright.sync_api import expect

from tests.e2e.test_review_actions import new_run, open_run, shoot
from tests.support.browser import signed_in_page

pytestmark = pytest.mark.browser


def test_policy_change_then_pause_and_resume_at_stage_boundary(browser, sqlite_stack):
    # Stages long enough (a few seconds each with today's env speed) that the pause lands in the first one.
    run_id = new_run(sqlite_stack, total_episodes=40, stage_episodes=20)
    page, errors = open_run(browser, sqlite_stack, run_id)

    # Switching the living run to fully automatic approves the pending proposal at once.
    page.select_option("#approval-mode", "auto")
    expect(page.locator("#run-state")).not_to_have_text("awaiting review", timeout=30_000)
    expect(page.locator("#audit")).to_contain_text("policy → auto", timeout=30_000)
    decisions = sqlite_stack.run(run_id)["decisions"]
    assert decisions[0]["action"] == "approve" and decisions[0]["actor"] == "auto"

    # Pause while the stage trains: it acts at the stage boundary, not mid-stage.
    page.locator("#pause").click()
    run = sqlite_stack.run(run_id)
    if run["state"] != "paused":
        expect(page.locator("#run-control")).to_contain_text("pause requested")
    expect(page.locator("#run-state")).to_have_text("paused", timeout=180_000)
    paused = sqlite_stack.run(run_id)
    assert paused["episodes_done"] == 20  # exactly one stage: the pause waited for its boundary
    time.sleep(3)
    assert sqlite_stack.run(run_id)["episodes_done"] == paused["episodes_done"]  # nothing trains while paused
    expect(page.locator("#resume")).to_be_enabled()
    expect(page.locator("#pause")).to_be_disabled()
    expect(page.locator("#budget-progress")).to_have_attribute("value", str(paused["episodes_done"]))
    shoot(page, "run-paused.png")

    page.locator("#resume").click()
    expect(page.locator("#run-state")).not_to_have_text("paused", timeout=30_000)
    expect(page.locator("#run-state")).to_have_text("done", timeout=240_000)
    expect(page.locator("#episode-count")).to_have_text("40", timeout=30_000)
    expect(page.locator("#budget-progress")).to_have_attribute("value", "40")
    expect(page.locator("#audit")).to_contain_text("pause")
    expect(page.locator("#audit")).to_contain_text("resume")
    expect(page.locator("#pause")).to_be_disabled()
    assert errors == []


def test_manual_reward_auto_curriculum_policy(sqlite_stack):
    run = (
        sqlite_stack.http.post(
            "/api/runs", json={"total_episodes": 4, "stage_episodes": 4, "approval_mode": "auto_curriculum"}
        )
        .raise_for_status()
        .json()
    )
    state = sqlite_stack.wait_state(run["id"], "awaiting_review", "training", "done", timeout=120)
    proposal = sqlite_stack.http.get(f"/api/runs/{run['id']}/proposals").json()[0]
    reward_changed = proposal["reward_code"] != proposal["base_reward_code"]
    # A changed reward waits for a person; an unchanged one (only the curriculum moves) goes on by itself.
    assert (state["state"] == "awaiting_review") == reward_changed
    bad = sqlite_stack.http.put(f"/api/runs/{run['id']}/approval-mode", json={"approval_mode": "sometimes"})
    assert bad.status_code == 422 and "approval_mode" in bad.text
    if reward_changed:
        sqlite_stack.http.post(f"/api/proposals/{proposal['id']}/approve", json={}).raise_for_status()
    sqlite_stack.wait_state(run["id"], "done", timeout=180)
    ended = sqlite_stack.http.put(f"/api/runs/{run['id']}/approval-mode", json={"approval_mode": "auto"})
    assert ended.status_code == 409 and "ended" in ended.json()["detail"]


@pytest.fixture(scope="module")
def trained_run(browser, sqlite_stack):
    """A run watched live, with the browser dropping off the network while the rest of it trains.

    The run starts under manual review, so it holds at a stage boundary while the page goes offline (a run
    that trains freely can finish before the browser is cut off on a fast machine); switching it to automatic
    then trains the remaining stages with nobody watching."""
    run_id = new_run(sqlite_stack, name="live run", total_episodes=18, stage_episodes=6)
    page, errors = open_run(browser, sqlite_stack, run_id)
    proposals = sqlite_stack.http.get(f"/api/runs/{run_id}/proposals").json()
    sqlite_stack.http.post(f"/api/proposals/{proposals[0]['id']}/approve", json={}).raise_for_status()
    # The first stage is watched live: its progress bar and the ETA follow the streamed episodes.
    expect(page.locator("#stage-progress")).to_have_attribute("max", "6", timeout=60_000)
    expect(page.locator("#eta")).to_contain_text("ETA", timeout=180_000)
    sqlite_stack.wait_for(
        lambda: (r := sqlite_stack.run(run_id))["state"] == "awaiting_review" and r["episodes_done"] == 6,
        timeout=180,
        what="the first stage trained and the second proposal awaiting review",
    )
    expect(page.locator("#episode-count")).to_have_text("6", timeout=30_000)  # the page saw the first stage
    expect(page.locator("#last-update")).not_to_have_text("—")
    expect(page.locator("#live-status")).to_have_text("live")
    page.context.set_offline(True)
    expect(page.locator("#live-status")).to_have_text("offline", timeout=10_000)
    # Training goes on while the browser is away ...
    mode = sqlite_stack.http.put(f"/api/runs/{run_id}/approval-mode", json={"approval_mode": "auto"})
    mode.raise_for_status()
    sqlite_stack.wait_state(run_id, "done", timeout=300)
    frozen = int(page.locator("#episode-count").inner_text())
    page.context.set_offline(False)
    # ... and the page catches up from its last event id: every episode exactly once.
    expect(page.locator("#run-state")).to_have_text("done", timeout=60_000)
    expect(page.locator("#episode-count")).to_have_text("18", timeout=30_000)
    expect(page.locator("#last-episode")).to_have_text("17")
    xs = page.evaluate("document.getElementById('chart-return').data[0].x")
    assert xs == list(range(18))
    components = page.evaluate("document.getElementById('chart-components').data.map(t => t.name)")
    assert "progress" in components
    cells = page.evaluate("document.getElementById('chart-curriculum').data.map(t => t.x.length)")
    assert sum(cells) >= 3
    shoot(page, "run-page.png")
    yield {"id": run_id, "frozen": frozen, "errors": errors}
    page.context.close()


def test_live_charts_catch_up_after_the_connection_drops(trained_run):
    assert trained_run["frozen"] == 6  # the other twelve episodes were missed while offline, then caught up
    assert trained_run["errors"] == []


def test_evaluation_table_in_the_papers_layout(browser, sqlite_stack, trained_run):
    """`learningflow eval --run-id` stores the S/C/TO matrix of the run's checkpoint; the run page shows it."""
    run_id = trained_run["id"]
    checkpoint = Path(sqlite_stack.env["LEARNINGFLOW_DATA_DIR"]) / "checkpoints" / f"run{run_id}" / "stage2.zip"
    cmd = [sys.executable, "-m", "learningflow.cli.main", "eval", str(checkpoint), "--run-id", str(run_id)]
    cmd += ["-n", "1", "-s", "merging", "-d", "empty", "-d", "low", "--controller", "highway", "--processes", "1"]
    done = subprocess.run(cmd, env=sqlite_stack.env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    page = browser.new_page(viewport={"width": 1280, "height": 900})
    sqlite_stack.login(page)
    page.goto(f"{sqlite_stack.base_url}/runs/{run_id}")
    table = page.locator("#evaluation-section table.evaluation")
    expect(table.locator("thead th.density")).to_have_text(["Empty", "Low density"])
    expect(table.locator("tbody tr")).to_have_count(1)
    expect(table.locator("tbody th")).to_have_text("Merging")
    cells = [int(t) for t in table.locator("tbody td").all_inner_texts()]
    assert len(cells) == 6 and cells[0] + cells[1] + cells[2] == 100 and cells[3] + cells[4] + cells[5] == 100


def test_html_report_renders_offline_and_pdf_has_pages(browser, sqlite_stack, trained_run, tmp_path):
    run_id = trained_run["id"]
    html = sqlite_stack.http.get(f"/runs/{run_id}/report.html")
    assert html.status_code == 200 and "attachment" in html.headers["content-disposition"]
    report = tmp_path / "report.html"
    report.write_bytes(html.content)
    context = browser.new_context(offline=True)
    page = context.new_page()
    requests: list[str] = []
    page.on("request", lambda r: requests.append(r.url))
    page.goto(report.as_uri())
    expect(page.locator("body")).to_have_attribute("data-charts-rendered", "true", timeout=30_000)
    assert page.locator(".main-svg").count() >= 5
    expect(page.locator("#chart-outcomes .legendtext", has_text="success")).to_be_visible()
    assert all(u.startswith(("file:", "data:")) for u in requests)  # self-contained: nothing fetched
    shoot(page, "report.png")
    context.close()

    pdf = sqlite_stack.http.get(f"/runs/{run_id}/report.pdf", timeout=120)
    assert pdf.status_code == 200 and pdf.content.startswith(b"%PDF")
    assert len(re.findall(rb"/Type\s*/Page(?!s)", pdf.content)) >= 2

    md = sqlite_stack.http.get(f"/runs/{run_id}/report.md").text
    assert md.startswith("# Run report: live run")
    assert "| Merging |" in md and "Empty S | C | TO |" in md  # the evaluation, as in the paper's table
    assert "## Audit trail" in md and "| auto | approve |" in md
    assert re.search(r"^\| 2 \| done \| `[a-z]+/[a-z]+` \| `[0-9a-f]{12}` \| 6 \|", md, re.M)  # per-stage outcomes
    data = sqlite_stack.http.get(f"/runs/{run_id}/report.json").json()
    assert data["series"]["episodes"] == 18 and len(data["proposals"]) == 3
    assert sum(data["series"]["count"]) == 18
    assert [st["episodes"] for st in data["stages"]] == [6, 6, 6]
    assert all(st["success"] + st["collision"] + st["timeout"] == pytest.approx(100, abs=0.2) for st in data["stages"])
    assert data["reward_versions"][0]["code_hash"] == data["audit"][0]["code_hash"]


def test_episode_replay_of_a_stage_checkpoint(browser, sqlite_stack, trained_run):
    run_id = trained_run["id"]
    page, errors = signed_in_page(browser, sqlite_stack, None)
    # The worker samples one episode of every stage it trains; asking for the same one reuses it.
    sampled = sqlite_stack.wait_for(
        lambda: len(r := sqlite_stack.http.get(f"/api/runs/{run_id}/replays").json()) == 3 and r,
        timeout=120,
        what="a replay sampled by the worker for each of the 3 stages",
    )
    assert sorted(r["stage_index"] for r in sampled) == [0, 1, 2]
    page.goto(f"{sqlite_stack.base_url}/runs/{run_id}")
    page.select_option("#replay-stage", "2")
    page.locator("#replay-record").click()
    canvas = page.locator("#replay-canvas")
    expect(canvas).to_have_attribute("data-frame", "0", timeout=120_000)
    replays = [r for r in sqlite_stack.http.get(f"/api/runs/{run_id}/replays").json() if r["stage_index"] == 2]
    assert len(replays) == 1 and replays[0]["frames"] >= 2
    frames = replays[0]["frames"]
    page.locator("#replay-play").click()  # the animation runs through the frames
    expect(canvas).not_to_have_attribute("data-frame", "0", timeout=10_000)
    page.locator("#replay-slider").fill(str(frames - 1))
    expect(page.locator("#replay-frame")).to_contain_text(replays[0]["outcome"])
    data = sqlite_stack.http.get(f"/api/replays/{replays[0]['id']}").json()["data"]
    assert data["lanes"] and all(len(f["ego"]) == 4 for f in data["frames"])
    bad = sqlite_stack.http.post(f"/api/runs/{run_id}/replays", json={"cell": "nowhere/fast"})
    assert bad.status_code == 400 and "valid cells" in bad.json()["detail"]
    shoot(page, "replay.png")
    assert errors == []


@pytest.fixture(scope="module")
def second_run(sqlite_stack, trained_run):
    """A short second run to compare with the trained one."""
    other = (
        sqlite_stack.http.post(
            "/api/runs", json={"name": "second run", "total_episodes": 4, "stage_episodes": 4, "approval_mode": "auto"}
        )
        .raise_for_status()
        .json()
    )
    sqlite_stack.wait_state(other["id"], "done", timeout=180)
    return other


def test_compare_page_overlays_runs(browser, sqlite_stack, trained_run, second_run):
    other = second_run
    page, errors = signed_in_page(browser, sqlite_stack, "/compare")
    expect(page.locator("#compare-exports")).to_contain_text("pick at least one run and press Compare")
    expect(page.locator("#compare-exports a")).to_have_count(0)
    page.goto(f"{sqlite_stack.base_url}/compare?runs={trained_run['id']}&runs={other['id']}")
    expect(page.locator("body")).to_have_attribute("data-compare-rendered", "true", timeout=30_000)
    expect(page.locator("#compare-success .legendtext")).to_have_count(2)
    expect(page.locator("#compare-table tbody tr")).to_have_count(2)
    expect(page.locator(f"#compare-table tr[data-run-id='{other['id']}'] .n")).to_have_text("4 ep.")
    config = page.locator("#compare-config")  # each run's configuration side by side, differences marked
    expect(config.locator("tr.differs th").first).to_contain_text("differs")
    expect(config.locator("tr", has_text="Learner")).to_contain_text("net 256-128, gamma 0.99")
    page.locator("#nav-compare").click()  # Compare is in the top navigation
    page.wait_for_url("**/compare")
    page.go_back()
    query = f"runs={trained_run['id']}&runs={other['id']}"
    links = page.locator("#compare-exports a")
    expect(links).to_have_text(["HTML", "Markdown", "JSON", "PDF"])
    assert [links.nth(i).get_attribute("href") for i in range(4)] == [
        f"/compare/report.{fmt}?{query}" for fmt in ("html", "md", "json", "pdf")
    ]
    with page.expect_download() as download:  # the link downloads the comparison as a file
        links.nth(2).click()
    assert download.value.suggested_filename == f"learningflow-compare-{trained_run['id']}-{other['id']}.json"
    shoot(page, "compare.png")
    bad = page.goto(f"{sqlite_stack.base_url}/compare?runs=999999")
    assert bad.status == 404
    assert errors == []


def test_comparison_report_renders_offline_and_pdf_has_pages(browser, sqlite_stack, trained_run, second_run, tmp_path):
    ids = [trained_run["id"], second_run["id"]]
    query = "&".join(f"runs={i}" for i in ids)
    html = sqlite_stack.http.get(f"/compare/report.html?{query}")
    assert html.status_code == 200 and "attachment" in html.headers["content-disposition"]
    report = tmp_path / "comparison.html"
    report.write_bytes(html.content)
    context = browser.new_context(viewport={"width": 1280, "height": 900})
    context.set_offline(True)
    page = context.new_page()
    errors: list[str] = []
    requests: list[str] = []
    page.on("pageerror", lambda exc: errors.append(str(exc)))
    page.on("request", lambda r: requests.append(r.url))
    page.goto(report.as_uri())
    expect(page.locator("body")).to_have_attribute("data-charts-rendered", "true", timeout=30_000)
    for chart in ("compare-success", "compare-collision", "compare-return"):  # one trace per run
        traces = page.evaluate(f"document.getElementById('{chart}').data.map(t => [t.name, t.x.length])")
        assert traces == [[f"#{ids[0]} live run", 18], [f"#{ids[1]} second run", 4]], chart
    expect(page.locator("#compare-success .legendtext")).to_have_count(2)
    expect(page.locator("#compare-config tbody tr")).to_have_count(2)
    if sqlite_stack.http.get(f"/api/runs/{ids[0]}/evaluations").json():  # stored by the evaluation-table test
        expect(page.locator(f"#compare-evaluation tr[data-run-id='{ids[0]}'] th")).to_contain_text("live run")
    expect(page.locator("body")).to_contain_text(f"No evaluation stored for #{ids[1]} second run")
    assert all(u.startswith(("file:", "data:")) for u in requests)  # self-contained: nothing fetched
    assert errors == []
    shoot(page, "comparison-report.png")
    context.close()

    pdf = sqlite_stack.http.get(f"/compare/report.pdf?{query}", timeout=120)
    assert pdf.status_code == 200 and pdf.content.startswith(b"%PDF")
    assert len(re.findall(rb"/Type\s*/Page(?!s)", pdf.content)) >= 1
    missing = sqlite_stack.http.get(f"/compare/report.pdf?runs={ids[0]}&runs=999999")
    assert missing.status_code == 404 and "run 999999 does not exist" in missing.json()["detail"]


@pytest.mark.slow  # 8 cell tasks on a one-thread worker: up to minutes on a loaded machine
def test_evaluate_button_fans_the_matrix_out_and_shows_it(browser, sqlite_stack, trained_run):
    run_id = trained_run["id"]
    before = len(sqlite_stack.http.get(f"/api/runs/{run_id}/evaluations").json())
    page, errors = signed_in_page(browser, sqlite_stack, f"/runs/{run_id}")
    page.fill("#evaluate-episodes", "0")
    page.locator("#evaluate").click()
    expect(page.locator("#evaluate-error")).to_contain_text("greater than or equal to 1")
    page.fill("#evaluate-episodes", "1")
    page.locator("#evaluate").click()
    expect(page.locator("#evaluate-status")).to_contain_text("evaluating 8 cells")
    # (the run is `evaluating` meanwhile; with one episode per cell that can pass too fast to observe)
    expect(page.locator("#evaluate-status")).to_have_text("evaluation stored", timeout=240_000)
    expect(page.locator("#evaluation-box table.evaluation")).to_be_visible()
    expect(page.locator("#run-state")).to_have_text("done")
    rows = sqlite_stack.http.get(f"/api/runs/{run_id}/evaluations").json()
    assert len(rows) == before + 1 and rows[-1]["episodes_per_cell"] == 1 and len(rows[-1]["cells"]) == 8
    assert errors == []


def charts_page(browser, stack, run_id: int):
    """A signed-in page on the run, once its charts have drawn; and the page errors it collects."""
    page, errors = signed_in_page(browser, stack, f"/runs/{run_id}")
    page.wait_for_selector("#chart-eps .main-svg")
    return page, errors


def test_charts_mark_stage_boundaries_and_smoothing_is_selectable(browser, sqlite_stack, trained_run):
    page, errors = charts_page(browser, sqlite_stack, trained_run["id"])
    marks = sqlite_stack.http.get(f"/api/runs/{trained_run['id']}/series").json()["marks"]
    assert [(m["stage_index"], m["first_episode"]) for m in marks] == [(0, 0), (1, 6), (2, 12)]
    for chart in ("chart-outcomes", "chart-return", "chart-components", "chart-curriculum", "chart-eps"):
        shapes = page.evaluate(f"document.getElementById('{chart}').layout.shapes.map(s => s.x0)")
        assert shapes == [6, 12], chart  # a line at each stage boundary
    hover = page.evaluate("document.getElementById('chart-outcomes').data.at(-1).hovertext")
    assert hover[0].startswith(f"stage 1: proposal #{marks[1]['proposal_id']}")
    page.select_option("#smoothing", "5")
    expect(page.locator("#chart-outcomes .gtitle")).to_have_text("Outcomes, rolling 5 episodes")
    page.reload()  # the choice is kept
    expect(page.locator("#smoothing")).to_have_value("5")
    assert errors == []


def test_x_axis_by_episode_timestep_or_training_time(browser, sqlite_stack, trained_run):
    run_id = trained_run["id"]
    data = sqlite_stack.http.get(f"/api/runs/{run_id}/series").json()
    episodes = sqlite_stack.http.get(f"/api/runs/{run_id}/episodes").json()
    assert data["timestep"] == [e["timestep"] for e in episodes]  # one bin per episode in this short run
    assert all(b >= a for a, b in zip(data["wall"], data["wall"][1:], strict=False))  # stages end to end
    assert data["wall"][-1] > data["stage_offsets"]["2"] > data["stage_offsets"]["1"] > 0
    page, errors = charts_page(browser, sqlite_stack, run_id)
    xs = "document.getElementById('chart-return').data[0].x"
    title = "document.getElementById('chart-return').layout.xaxis.title.text"
    shapes = "document.getElementById('chart-return').layout.shapes.map(s => s.x0)"
    assert page.evaluate(xs) == list(range(len(episodes))) and page.evaluate(title) == "episode"
    live = page.evaluate(  # streamed episodes merge into the same positions as the server's bins
        "(eps) => { const s = LFCharts.emptySeries();"
        " for (const e of eps) LFCharts.addEpisode(s, e, e.stage_index, 0); return [s.timestep, s.wall]; }",
        episodes,
    )
    assert live[0] == data["timestep"] and live[1] == pytest.approx(data["wall"], abs=0.01)
    page.select_option("#x-axis", "timestep")
    assert page.evaluate(xs) == data["timestep"] and page.evaluate(title) == "env timesteps"
    assert page.evaluate(shapes) == [data["timestep"][5], data["timestep"][11]]  # the end of each stage before
    page.select_option("#x-axis", "wall")
    assert page.evaluate(xs) == pytest.approx(data["wall"]) and page.evaluate(title) == "training time (s)"
    offsets = data["stage_offsets"]
    assert page.evaluate(shapes) == pytest.approx([offsets["1"], offsets["2"]])
    page.reload()  # the choice is kept, here and on the compare page
    expect(page.locator("#x-axis")).to_have_value("wall")
    page.goto(f"{sqlite_stack.base_url}/compare?runs={run_id}")
    page.wait_for_function("document.body.dataset.compareRendered === 'true'")
    expect(page.locator("#x-axis")).to_have_value("wall")
    assert page.evaluate("document.getElementById('compare-return').data[0].x") == pytest.approx(data["wall"])
    assert errors == []


def test_a_stage_checkpoint_downloads_as_an_sb3_zip_that_ppo_loads(sqlite_stack, trained_run):
    import io

    from stable_baselines3 import PPO

    run_id = trained_run["id"]
    page = sqlite_stack.http.get(f"/runs/{run_id}").text
    assert f'href="/runs/{run_id}/stages/1/model.zip"' in page  # linked from the run page
    response = sqlite_stack.http.get(f"/runs/{run_id}/stages/1/model.zip")
    assert response.status_code == 200 and response.headers["content-type"] == "application/zip"
    assert f"learningflow-run{run_id}-stage1-ppo.zip" in response.headers["content-disposition"]
    model = PPO.load(io.BytesIO(response.content), device="cpu")
    action, _ = model.predict(model.observation_space.sample(), deterministic=True)
    assert model.action_space.contains(action)
    missing = sqlite_stack.http.get(f"/runs/{run_id}/stages/99/model.zip")
    assert missing.status_code == 404 and "no checkpoint of stage 99" in missing.json()["detail"]
