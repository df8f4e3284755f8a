"""At 390 px (a phone) the index, run and proposal pages never scroll sideways: wide tables and code scroll
inside their card."""

from __future__ import annotations

import pytest

from tests.e2e.test_review_actions import new_run

pytestmark = pytest.mark.browser


def test_no_horizontal_scroll_at_390_px(browser, sqlite_stack):
    run_id = new_run(sqlite_stack, name="a run with a rather long name to make the runs table wide enough")
    proposal_id = sqlite_stack.run(run_id)["latest_proposal"]["id"]
    page = browser.new_page(viewport={"width": 390, "height": 844})
    sqlite_stack.login(page)
    for path in ("/", f"/runs/{run_id}", f"/proposals/{proposal_id}"):
        page.goto(sqlite_stack.base_url + path)
        page.wait_for_selector("#reward-diff .cm-editor" if path != "/" else "table")
        width = page.evaluate("document.documentElement.scrollWidth")
        assert width <= 390, f"{path} is {width} px wide at a 390 px viewport"
    page.close()
