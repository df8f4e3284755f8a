"""Steering in a real browser against a real worker: the reviewer overrides the curriculum cell and the eps in
the review panel's grid and approves; the stage trains that cell and the audit trail shows the edit."""

from __future__ import annotations

import pytest
from playwright.sync_api import expect

from tests.e2e.test_review_actions import new_run, open_run
from tests.support.browser import signed_in_page

pytestmark = pytest.mark.browser


def test_override_the_cell_in_the_grid_and_approve(browser, sqlite_stack):
    run_id = new_run(sqlite_stack, total_episodes=2, stage_episodes=2)
    page, errors = open_run(browser, sqlite_stack, run_id)
    grid = page.locator("#cell-grid")
    expect(grid.locator("td.picked")).to_have_count(1)
    expect(grid.locator("td.picked")).to_contain_text("agents")  # the agents' pick is marked
    expect(grid.locator("input[name=cell]")).to_have_count(16)  # 4 densities x 4 motion modes
    grid.get_by_label("low/normal", exact=True).check()
    page.fill("#stage-eps", "0")
    page.fill("#approve-comment", "low density straight away")
    page.locator("#approve").click()
    expect(page.locator("#audit")).to_contain_text("curriculum edited: empty/normal → low/normal", timeout=30_000)
    expect(page.locator("#audit")).to_contain_text("eps set to 0")
    sqlite_stack.wait_state(run_id, "done", timeout=180)
    episodes = sqlite_stack.http.get(f"/api/runs/{run_id}/episodes").json()
    assert len(episodes) == 2 and {e["cell"] for e in episodes} == {"low/normal"}
    (decision,) = sqlite_stack.run(run_id)["decisions"]
    assert decision["comment"] == "low density straight away" and decision["final_cell"] == "low/normal"
    page.reload()  # a finished run says done, without a stage bar; stages are numbered from 0 everywhere
    expect(page.locator("#stage-row")).to_be_hidden()
    expect(page.locator("#budget-text")).to_have_text("2 / 2 episodes · 1 of 1 stages done · done")
    expect(page.locator("#proposals")).to_contain_text("0")
    assert errors == []


def test_compare_two_replays_side_by_side_and_mark_the_better(browser, sqlite_stack):
    run_id = new_run(sqlite_stack, total_episodes=2, stage_episodes=2)
    proposal = sqlite_stack.run(run_id)["latest_proposal"]
    sqlite_stack.http.post(f"/api/proposals/{proposal['id']}/approve", json={}).raise_for_status()
    sqlite_stack.wait_state(run_id, "done", timeout=180)
    left, right = (
        sqlite_stack.http.post(f"/api/runs/{run_id}/replays", json={"seed": s}, timeout=120).raise_for_status().json()
        for s in (3, 4)
    )
    page, errors = signed_in_page(browser, sqlite_stack, f"/runs/{run_id}")
    expect(page.locator("#preferences-empty")).to_be_visible()
    page.select_option("#compare-left", str(left["id"]))
    page.select_option("#compare-right", str(right["id"]))
    page.locator("#compare-open").click()
    expect(page.locator("#replay-second")).to_be_visible()
    expect(page.locator("#replay-caption-1")).to_contain_text(f"#{right['id']}")
    page.locator("#replay-play").click()  # one play button drives both canvases
    expect(page.locator("#replay-canvas")).not_to_have_attribute("data-frame", "0", timeout=10_000)
    expect(page.locator("#replay-canvas-2")).not_to_have_attribute("data-frame", "0")
    page.locator(".prefer-tag[value='too timid']").check()
    page.fill("#prefer-comment", "the left one merges earlier")
    page.locator("#prefer-left").click()
    expect(page.locator("#prefer-result")).to_have_text("Stored: left is better.")
    expect(page.locator("#preferences")).to_contain_text("too timid", timeout=30_000)  # shown live
    (stored,) = sqlite_stack.http.get(f"/api/runs/{run_id}/preferences").json()
    assert (stored["better"]["id"], stored["worse"]["id"]) == (left["id"], right["id"])
    assert stored["tags"] == ["too timid"] and stored["comment"] == "the left one merges earlier"
    assert errors == []
