"""A failed round on the run page, in a real browser against the live stack and the OpenAI test server: the
page says the round failed and offers re-plan, write the reward by hand, continue with the active reward."""

from __future__ import annotations

import pytest
from playwright.sync_api import expect

from tests.agents.test_failed_rounds_live import FAILING, ONE_STAGE
from tests.agents.test_llm_team_live import _script, _settled, _start
from tests.e2e.conftest import browser  # noqa: F401 (the Chromium fixture)
from tests.support.browser import signed_in_page

pytestmark = pytest.mark.browser


def test_the_page_offers_a_way_on_from_a_failed_round(browser, agent_stack, server):  # noqa: F811
    server.enqueue(*_script(FAILING, curriculum=["nope"] * 3))  # no cell and no reward
    run_id = _start(agent_stack, **ONE_STAGE)
    failed = _settled(agent_stack, run_id)["latest_proposal"]
    assert failed["status"] == "failed"
    page, errors = signed_in_page(browser, agent_stack, f"/runs/{run_id}")
    expect(page.locator("#failed-round")).to_contain_text("This planning round failed")
    for button in ("#replan", "#edit", "#keep-reward"):
        expect(page.locator(button)).to_be_visible()
    expect(page.locator("#approve")).to_have_count(0)  # nothing to approve as it is
    page.locator("#keep-reward").click()  # the round chose no cell: the page asks for one first
    expect(page.locator("#action-error")).to_contain_text("pick one in the grid")
    page.locator("#cell-grid").get_by_label("low/normal", exact=True).check()
    page.locator("#keep-reward").click()
    agent_stack.wait_state(run_id, "done", timeout=180)
    (decision,) = agent_stack.run(run_id)["decisions"]
    assert decision["final_cell"] == "low/normal" and decision["final_code"] == failed["base_reward_code"]
    assert errors == []
