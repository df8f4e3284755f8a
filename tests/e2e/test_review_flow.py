"""End to end in a real browser: create a run from the form, review, approve, watch it train live."""

from __future__ import annotations

import re

import pytest
from playwright.sync_api import expect

from tests.support.browser import click_for_response, signed_in_page

pytestmark = pytest.mark.browser


def test_create_approve_and_watch_live(browser, sqlite_stack, tmp_path):
    page, errors = signed_in_page(browser, sqlite_stack, "/")
    expect(page.get_by_text("no LLM").first).to_be_visible()

    page.fill("input[name=name]", "browser run")
    page.fill("input[name=total_episodes]", "16")
    page.fill("input[name=stage_episodes]", "8")
    page.get_by_role("button", name="Create run").click()
    expect(page).to_have_url(re.compile(r"/runs/\d+$"))

    # The first proposal arrives live: curriculum choice, analyses, reward diff.
    expect(page.locator("#proposal-status")).to_have_text("pending", timeout=60_000)
    expect(page.locator("#proposal-cell")).to_have_text("empty/normal")
    expect(page.locator(".analysis").first).to_contain_text("Rule-based curriculum analysis")
    expect(page.locator("#reward-diff .cm-mergeView")).to_be_visible()
    first_id = page.locator("#proposal").get_attribute("data-proposal-id")

    approved = click_for_response(page, page.get_by_role("button", name="Approve"), "**/api/proposals/*/approve")
    assert approved.status == 200
    # Episodes stream into the plotly charts while the worker trains.
    expect(page.locator("#chart-outcomes .main-svg").first).to_be_visible(timeout=120_000)
    expect(page.locator("#episode-count")).to_have_text("8", timeout=120_000)
    expect(page.locator("#chart-components .legendtext", has_text="progress")).to_be_visible()

    # The next proposal appears, diffed against the now active reward.
    expect(page.locator("#proposal")).not_to_have_attribute("data-proposal-id", first_id, timeout=120_000)
    expect(page.locator("#proposal-status")).to_have_text("pending")
    expect(page.locator("#reward-diff .cm-mergeView")).to_be_visible()
    # The stage just trained can be replayed: the replay form offers it without a reload.
    expect(page.locator("#replay-stage option")).to_have_count(1)
    expect(page.locator("#replay-record")).to_be_enabled()
    page.screenshot(path=str(tmp_path / "run-page.png"), full_page=True)

    # A reload (a reconnecting browser) replays every stored episode.
    page.reload()
    expect(page.locator("#episode-count")).to_have_text("8", timeout=30_000)
    assert errors == []
