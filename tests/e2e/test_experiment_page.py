"""The experiments pages in a real browser against a real worker: the form refuses a bad grid with the field
named, creates a tiny experiment, and the page streams every run's progress until the table is filled."""

from __future__ import annotations

import re

import pytest
from playwright.sync_api import expect

from tests.e2e.test_review_actions import shoot
from tests.support.browser import signed_in_page

pytestmark = [pytest.mark.browser, pytest.mark.slow]  # 2-3 min of training and evaluation: run with -m slow


def test_create_an_experiment_from_the_form_and_watch_it_fill_the_table(browser, sqlite_stack):
    page, errors = signed_in_page(browser, sqlite_stack, "/")
    page.click("#nav-experiments")
    expect(page.locator("h1")).to_have_text("Experiments")

    form = page.locator("#new-experiment")
    form.locator("input[name=scenarios][value=merging]").check()
    form.locator("input[name=methods][value=vanilla]").check()
    form.locator("input[name=methods][value=learningflow]").check()
    form.locator("input[name=seeds]").fill("0, 0")
    form.locator("input[name=total_episodes]").fill("2")
    form.locator("input[name=stage_episodes]").fill("2")
    form.locator("input[name=eval_episodes]").fill("1")
    form.locator("button[type=submit]").click()
    expect(page.locator(".error[data-field=seeds]")).to_contain_text("repeated: 0")  # said at the field
    assert form.locator("input[name=total_episodes]").input_value() == "2"  # what was typed stays

    form.locator("input[name=seeds]").fill("0, 1")
    form.locator("input[name=name]").fill("browser grid")
    form.locator("button[type=submit]").click()
    page.wait_for_url(re.compile(r"/experiments/\d+$"))
    expect(page.locator("h1")).to_contain_text("browser grid")
    expect(page.locator("#stream-state")).to_have_text("live", timeout=30_000)
    expect(page.locator("#experiment-runs tbody tr")).to_have_count(4)
    expect(page.locator("#table-empty")).to_be_visible()  # nothing evaluated yet: said, not an empty grid

    # The runs go on; the one stream brings their progress, the table fills in as evaluations land.
    expect(page.locator("#experiment-status")).to_have_text("done", timeout=300_000)
    expect(page.locator("#stream-state")).to_have_text("finished", timeout=30_000)
    expect(page.locator("#table-one tbody tr")).to_have_count(2, timeout=30_000)
    expect(page.locator("#experiment-counts")).to_have_text("4 / 4 runs finished, 4 evaluated")
    expect(page.locator("#differences tbody tr")).to_have_count(1)
    expect(page.locator("#differences td.verdict").first).to_contain_text(re.compile(r"seeds|better|worse"))
    expect(page.locator("#experiment-runs [data-field=state]")).to_have_text(["done"] * 4)
    expect(page.locator("body")).to_have_attribute("data-charts-rendered", "true", timeout=30_000)
    assert page.locator("#curricula tbody tr").count() == 2  # the two learningflow runs' choices
    assert page.locator("#experiment-curves .modebar-btn").count() > 0  # the toolbar is there ...
    cloud = "#experiment-curves .modebar-btn[data-title*='Chart Studio'], .modebar-btn[data-title*='cloud' i]"
    assert page.locator(cloud).count() == 0  # ... without cloud actions
    shoot(page, "experiment.png")

    page.goto(sqlite_stack.base_url + "/experiments")
    row = page.locator("#experiment-list tr", has_text="browser grid")
    expect(row).to_contain_text("done")
    assert errors == []
    page.close()
