"""Steering in a real browser against a real worker: the reviewer overrides the curriculum cell and the eps in
the review panel's grid and approves; the stage trains that cell and the audit trail shows the edit."""

from __future__ import annotations

import pytest
from playwright.sync_api import expect

from tests.e2e.test_review_actions import new_run, open_run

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
    assert errors == []
