"""The review actions in a real browser against a real worker: edit-and-approve (a syntax error first,
shown on its line and blocking), reject with a required comment and re-plan, stale proposals, keyboard."""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest
from playwright.sync_api import expect

from tests.support.browser import signed_in_page

pytestmark = pytest.mark.browser

SCREENSHOTS = Path(__file__).resolve().parents[2] / "docs" / "screenshots"
BAD_CODE = "def reward(state):\n    progress = 0.02 * state.progress\n    total = (progress +\n    return total, {}\n"


def shoot(page, name: str) -> None:
    """Screenshots for the README, only when asked (LF_SCREENSHOTS=1), so test runs leave the tree clean."""
    if os.environ.get("LF_SCREENSHOTS") == "1":
        SCREENSHOTS.mkdir(parents=True, exist_ok=True)
        page.screenshot(path=str(SCREENSHOTS / name), full_page=True)


def new_run(stack, **fields) -> int:
    body = {"name": "review test", "total_episodes": 4, "stage_episodes": 4, "approval_mode": "manual", **fields}
    run = stack.http.post("/api/runs", json=body).raise_for_status().json()
    stack.wait_state(run["id"], "awaiting_review", timeout=120)
    return run["id"]


def open_run(browser, stack, run_id: int, width: int = 1280):
    page, errors = signed_in_page(browser, stack, f"/runs/{run_id}", width=width)
    expect(page.locator("#proposal-status")).to_have_text("pending", timeout=60_000)
    return page, errors


def test_edit_with_syntax_error_blocks_then_edit_and_approve(browser, sqlite_stack):
    run_id = new_run(sqlite_stack)
    page, errors = open_run(browser, sqlite_stack, run_id)
    proposal_id = int(page.locator("#proposal").get_attribute("data-proposal-id"))
    proposed = sqlite_stack.http.get(f"/api/proposals/{proposal_id}").json()["reward_code"]

    page.locator("body").press("e")  # keyboard access: e opens the editor
    expect(page.locator("#edit-panel")).to_be_visible()
    expect(page.locator("#editor .cm-content")).to_be_visible()
    page.evaluate("code => LFProposal.editor().setValue(code)", BAD_CODE)
    page.locator("#approve-edited").click()
    # The API's error is marked on line 3 of the editor and the approval is blocked.
    expect(page.locator("#editor .cm-lf-errorMessage")).to_contain_text("Line 3: syntax error", timeout=30_000)
    assert "line 3" not in page.locator("#editor .cm-lf-errorText").inner_text()  # said once, not "Line 3: line 3"
    expect(page.locator("#editor .cm-lf-errorLine")).to_have_count(1)
    expect(page.locator("#edit-result")).to_contain_text("Approval is blocked")
    assert sqlite_stack.http.get(f"/api/proposals/{proposal_id}").json()["status"] == "pending"
    assert sqlite_stack.run(run_id)["decisions"] == []
    shoot(page, "proposal-edit-error.png")

    # Fix it: a real edit typed into the editor, checked, then approved.
    page.evaluate("code => LFProposal.editor().setValue(code)", proposed)
    page.locator("#editor .cm-content").click()
    page.keyboard.press("Control+Home")
    page.keyboard.press("End")
    page.keyboard.press("Enter")
    page.keyboard.type("# reviewed: shaping kept small")
    page.locator("#validate").click()
    expect(page.locator("#edit-result")).to_contain_text("Checks and dry run passed", timeout=60_000)
    expect(page.locator("#editor .cm-lf-errorLine")).to_have_count(0)
    page.fill("#edit-comment", "added a note for the next reviewer")
    page.locator("#approve-edited").click()
    expect(page.locator("#proposal-status")).not_to_have_text("pending", timeout=60_000)

    decision = sqlite_stack.run(run_id)["decisions"][0]
    assert decision["action"] == "edit_approve"
    assert decision["proposed_code"] == proposed
    assert "# reviewed: shaping kept small" in decision["final_code"]
    assert "+    # reviewed: shaping kept small" in decision["diff"]
    assert decision["comment"] == "added a note for the next reviewer"
    expect(page.locator("#audit")).to_contain_text("edit_approve", timeout=30_000)
    expect(page.locator("#audit")).to_contain_text(decision["code_hash"][:12])
    sqlite_stack.wait_state(run_id, "done", timeout=180)
    assert errors == []


def test_reject_needs_comment_replans_and_stale_proposal(browser, sqlite_stack):
    run_id = new_run(sqlite_stack)
    page, errors = open_run(browser, sqlite_stack, run_id)
    first_id = page.locator("#proposal").get_attribute("data-proposal-id")

    page.locator("body").press("r")  # keyboard: r opens the rejection form with the comment focused
    expect(page.locator("#reject-comment")).to_be_focused()
    page.locator("#reject-send").click()  # no comment: refused in the page, nothing sent
    expect(page.locator("#action-error")).to_contain_text("needs a comment")
    assert sqlite_stack.http.get(f"/api/proposals/{first_id}").json()["status"] == "pending"
    # The API refuses a blank comment too, with what to fix.
    blank = sqlite_stack.http.post(f"/api/proposals/{first_id}/reject", json={"comment": "  "})
    assert blank.status_code == 422 and "comment" in blank.text

    page.fill("#reject-comment", "prefer a denser cell next")
    page.locator("#reject-send").click()
    # The agents re-plan with the comment in their prompts; the new proposal appears live.
    expect(page.locator("#proposal")).not_to_have_attribute("data-proposal-id", first_id, timeout=120_000)
    expect(page.locator("#proposal-status")).to_have_text("pending")
    second_id = page.locator("#proposal").get_attribute("data-proposal-id")
    assert sqlite_stack.http.get(f"/api/proposals/{first_id}").json()["status"] == "rejected"
    calls = sqlite_stack.http.get(f"/api/runs/{run_id}/agent-calls").json()
    replanned = [c for c in calls if c["proposal_id"] == int(second_id)]
    prompt = sqlite_stack.http.get(f"/api/agent-calls/{replanned[0]['id']}").json()["prompt"]
    assert "prefer a denser cell next" in prompt
    expect(page.locator("#audit")).to_contain_text("prefer a denser cell next", timeout=30_000)
    # The agent call log: role, provider, latency, tokens, cost; prompt and response open on demand.
    calls_table = page.locator("#agent-calls")
    expect(calls_table.locator("thead")).to_contain_text("Tokens (in/out)")
    expect(calls_table.locator("tbody tr").first).to_contain_text("ms")
    calls_table.locator("details.call summary").first.click()
    expect(calls_table.locator("details.call .call-text h4").first).to_have_text("Prompt")
    expect(calls_table.locator("details.call .call-text pre").first).not_to_be_empty()
    # A live refresh (every run event triggers one) keeps an opened call open with its text.
    page.evaluate("window.LFRunPage.refresh()")
    expect(page.locator("#agent-calls details.call[open] .call-text h4").first).to_have_text("Prompt")

    # A second reviewer has the proposal open; the run is stopped meanwhile: the proposal goes stale.
    other = browser.new_page(viewport={"width": 1280, "height": 900})
    sqlite_stack.login(other)
    other.goto(f"{sqlite_stack.base_url}/proposals/{second_id}")
    expect(other.locator("#approve")).to_be_visible()
    page.locator("#stop").click()
    page.locator("#stop").click()  # second click confirms
    expect(page.locator("#run-state")).to_have_text("stopped", timeout=30_000)
    expect(page.locator("#stale-banner")).to_be_visible(timeout=30_000)
    expect(page.locator("#approve")).to_have_count(0)
    expect(page.locator("#audit")).to_contain_text("stop")  # the refresh brought the new row ...
    expect(page.locator("#agent-calls details.call[open] .call-text h4").first).to_have_text("Prompt")  # ... kept it
    other.reload()
    expect(other.locator("#stale-banner")).to_contain_text("stale")
    expect(other.locator("#proposal-status")).to_have_text("stale")
    expect(other.locator("#approve")).to_have_count(0)
    late = sqlite_stack.http.post(f"/api/proposals/{second_id}/approve", json={})
    assert late.status_code == 409 and "stale" in late.json()["detail"]
    assert errors == []


def test_narrow_screen_candidates_ranking_and_keyboard_approve(browser, sqlite_stack):
    run_id = new_run(sqlite_stack, reward_candidates=2, rank_episodes=1)
    page, errors = open_run(browser, sqlite_stack, run_id, width=420)
    # K = 2 reward candidates: each with its sandbox check, warnings and short-evaluation rank.
    rows = page.locator("#candidates tbody tr")
    expect(rows).to_have_count(2)
    proposal_id = page.locator("#proposal").get_attribute("data-proposal-id")
    candidates = sorted(
        sqlite_stack.http.get(f"/api/proposals/{proposal_id}").json()["candidates"], key=lambda c: c["index"]
    )
    assert len(candidates) == 2 and {c["rank"] for c in candidates} == {1, 2}
    for i, c in enumerate(candidates):
        expect(rows.nth(i).locator("td").first).to_have_text(str(c["rank"]))
        expect(rows.nth(i).locator("td").nth(2)).to_have_text(c["error"] or "passed")
    expect(page.locator("#reward-diff .cm-mergeView")).to_be_visible()
    page.locator("#toggle-diff").click()  # unified diff instead of side by side
    expect(page.locator("#reward-diff .lf-unified-view")).to_be_visible()
    expect(page.locator("#toggle-diff")).to_have_attribute("aria-pressed", "true")
    # Off the network, Approve says the server is unreachable and decides nothing.
    page.context.set_offline(True)
    page.locator("#approve").click()
    expect(page.locator("#action-error")).to_contain_text("not reachable")
    assert sqlite_stack.run(run_id)["decisions"] == []
    page.context.set_offline(False)
    # Tab to the Approve button and press Enter: the review actions work without a mouse.
    page.locator("#approve").focus()
    page.keyboard.press("Enter")
    expect(page.locator("#proposal-status")).to_have_text("approved", timeout=60_000)
    assert sqlite_stack.run(run_id)["decisions"][0]["action"] == "approve"
    sqlite_stack.wait_state(run_id, "done", timeout=180)
    assert errors == []


GUTTER_OFFSETS = """(sel) => [...document.querySelectorAll(sel + ' .cm-editor')].flatMap((ed) => {
  const lines = [...ed.querySelectorAll('.cm-content .cm-line')];
  return [...ed.querySelectorAll('.cm-lineNumbers .cm-gutterElement')]
    .filter((n) => Number(n.textContent) > 0 && lines[Number(n.textContent) - 1])
    .map((n) => n.getBoundingClientRect().top - lines[Number(n.textContent) - 1].getBoundingClientRect().top);
})"""


def test_line_numbers_line_up_with_the_code_below_the_fold(browser, sqlite_stack):
    """CodeMirror measures only editors in the window: the diff below the fold is measured at creation anyway."""
    run_id = new_run(sqlite_stack)
    page, errors = open_run(browser, sqlite_stack, run_id, width=1280)
    page.wait_for_selector("#reward-diff .cm-editor .cm-line")
    assert page.evaluate("document.querySelector('#reward-diff').getBoundingClientRect().top") > 900  # below
    page.wait_for_function("document.querySelector('#reward-diff').style.visibility !== 'hidden'")
    offsets = page.evaluate(GUTTER_OFFSETS, "#reward-diff")
    assert len(offsets) >= 20 and max(map(abs, offsets)) <= 1, offsets  # not 4 px more per line (14 vs 18 px)
    assert page.evaluate("document.querySelector('#reward-diff').style.transform") == ""
    page.locator("#toggle-diff").click()  # the unified view, created while in view
    expect(page.locator("#reward-diff .lf-unified-view")).to_be_visible()
    offsets = page.evaluate(GUTTER_OFFSETS, "#reward-diff")
    assert offsets and max(map(abs, offsets)) <= 1, offsets
    # A 40-line reward in the editor, as a reviewer pastes one in.
    page.locator("body").press("e")
    expect(page.locator("#editor .cm-content")).to_be_visible()
    expect(page.locator("#editor .cm-editor")).to_have_class(re.compile(r"\bcm-focused\b"))  # focus waited for it
    body = "".join(f"    term_{i} = 0.01 * state.progress\n" for i in range(37))
    page.evaluate("code => LFProposal.editor().setValue(code)", f"def reward(state):\n{body}    return 0.0, {{}}\n")
    page.locator("#editor").scroll_into_view_if_needed()
    page.wait_for_function("document.querySelectorAll('#editor .cm-lineNumbers .cm-gutterElement').length > 20")
    offsets = page.evaluate(GUTTER_OFFSETS, "#editor")
    assert len(offsets) >= 20 and max(map(abs, offsets)) <= 1, offsets
    assert errors == []


def test_a_draft_survives_a_live_refresh_that_does_not_change_the_proposal(browser, sqlite_stack):
    """Another reviewer's policy change refreshes the page live; a half-typed rejection stays as it was."""
    run_id = new_run(sqlite_stack)
    page, errors = open_run(browser, sqlite_stack, run_id)
    page.locator("#reject").click()
    page.fill("#reject-comment", "half-typed: prefer")
    # The same policy again (the proposal stays pending and its panel unchanged), recorded as a control event.
    again = sqlite_stack.http.put(f"/api/runs/{run_id}/approval-mode", json={"approval_mode": "manual"})
    assert again.status_code == 200
    expect(page.locator("#audit")).to_contain_text("policy → manual")  # the live refresh arrived
    expect(page.locator("#reject-panel")).to_be_visible()
    expect(page.locator("#reject-comment")).to_have_value("half-typed: prefer")
    # A change the panel shows still replaces it: paused, the proposal cannot be decided until resumed.
    sqlite_stack.http.post(f"/api/runs/{run_id}/control", json={"action": "pause"}).raise_for_status()
    expect(page.locator("#proposal-panel")).to_contain_text("resume it to decide", timeout=30_000)
    assert errors == []
