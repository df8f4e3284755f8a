"""Accounts in a real browser: an admin creates a reviewer and reads the redacted settings, the server's
refusal of a self-demotion is shown, a viewer reads a proposal without decision controls, tokens are
created (shown once) and revoked."""

from __future__ import annotations

import re

import pytest
from playwright.sync_api import expect

from tests.support.browser import signed_in_page

pytestmark = pytest.mark.browser


def signed_in(browser, stack, username=None, password=None):
    return signed_in_page(browser, stack, None, username=username, password=password)


def test_admin_creates_a_reviewer_and_sees_settings_redacted(browser, sqlite_stack):
    stack = sqlite_stack
    page, errors = signed_in(browser, stack)
    page.locator("#nav-admin").click()
    page.wait_for_url("**/admin")

    form = page.locator("#new-user")
    form.locator("input[name=username]").fill("ui-reviewer")
    form.locator("input[name=password]").fill("short")
    form.locator("select[name=role]").select_option("reviewer")
    form.locator("button[type=submit]").click()
    expect(page.locator("#new-user-error")).to_contain_text("password")  # the API's 422, said per field
    form.locator("input[name=password]").fill("ui-reviewer-pass")
    form.locator("button[type=submit]").click()
    expect(page.locator("#users-status")).to_have_text("created ui-reviewer (reviewer)")
    row = page.locator('#user-rows tr[data-username="ui-reviewer"]')
    expect(row.locator("select.user-role")).to_have_value("reviewer")
    created = next(u for u in stack.http.get("/api/users").json() if u["username"] == "ui-reviewer")
    assert created["role"] == "reviewer" and not created["disabled"]

    row.locator("button.user-toggle").click()  # disable, then enable again
    expect(row.locator(".user-state")).to_have_text("disabled")
    row.locator("button.user-toggle").click()
    expect(row.locator(".user-state")).to_have_text("active")

    me = page.locator('#user-rows tr[data-username="admin"]')
    me.locator("select.user-role").select_option("viewer")
    expect(page.locator("#users-error")).to_contain_text("you cannot demote or disable your own account")
    expect(me.locator("select.user-role")).to_have_value("admin")  # the list shows what the server kept

    password = stack.env["LEARNINGFLOW_ADMIN_PASSWORD"]
    admin_password = page.locator('td[data-setting="admin_password"]')
    expect(admin_password).to_have_text("***")
    expect(page.locator('td[data-setting="database (effective)"]')).to_contain_text("sqlite:///")
    assert password not in page.content()

    reviewer, reviewer_errors = signed_in(browser, stack, "ui-reviewer", "ui-reviewer-pass")
    expect(reviewer.locator("#current-user")).to_have_text("ui-reviewer (reviewer)")
    expect(reviewer.locator("#nav-admin")).to_have_count(0)
    assert errors == [] and reviewer_errors == []
    page.close()
    reviewer.close()


def test_a_viewer_reads_a_proposal_but_cannot_decide(browser, sqlite_stack):
    stack = sqlite_stack
    run = stack.http.post("/api/runs", json={"name": "viewer reads", "total_episodes": 2, "stage_episodes": 2}).json()
    stack.wait_state(run["id"], "awaiting_review", timeout=60)
    proposal_id = stack.run(run["id"])["latest_proposal"]["id"]
    page, errors = signed_in(browser, stack, *stack.add_user("ui-viewer", "viewer"))

    page.goto(f"{stack.base_url}/proposals/{proposal_id}")
    expect(page.locator("#proposal-status")).to_have_text("pending")
    expect(page.locator("#viewer-note")).to_contain_text("Signed in as a viewer: you can read but not decide")
    expect(page.locator("#approve")).to_have_count(0)
    expect(page.locator("#reject")).to_have_count(0)
    page.locator("body").press("a")  # the approve shortcut does nothing for a viewer

    page.goto(f"{stack.base_url}/runs/{run['id']}")
    expect(page.locator("#live-status")).to_have_text("live", timeout=20_000)  # run.js runs without errors
    expect(page.locator("#run-viewer-note")).to_be_visible()
    for control in ("#pause", "#resume", "#stop", "#evaluate", "#approval-mode", "#approve"):
        expect(page.locator(control)).not_to_be_visible()
    expect(page.locator("#nav-admin")).to_have_count(0)
    assert stack.run(run["id"])["latest_proposal"]["status"] == "pending"
    assert stack.run(run["id"])["decisions"] == []

    page.goto(f"{stack.base_url}/admin")
    expect(page.locator("#error-page")).to_contain_text("this needs the admin role")
    assert errors == []
    page.close()


def test_tokens_are_created_once_and_revoked(browser, sqlite_stack):
    stack = sqlite_stack
    page, errors = signed_in(browser, stack, *stack.add_user("ui-token-viewer", "viewer"))
    page.locator("#nav-account").click()
    page.wait_for_url("**/account")
    expect(page.locator("#tokens-empty")).to_be_visible()

    page.locator("#new-token input[name=name]").fill("laptop script")
    page.locator("#new-token button[type=submit]").click()
    expect(page.locator("#new-token-box")).to_be_visible()
    expect(page.locator("#new-token-box")).to_contain_text("shown only once")
    expect(page.locator("#new-token-value")).to_have_text(re.compile(r"^lf_\S{20,}$"))
    token = page.locator("#new-token-value").inner_text()
    row = page.locator("#token-rows tr", has_text="laptop script")
    expect(row).to_have_count(1)
    bearer = {"Authorization": f"Bearer {token}"}
    assert stack.anonymous.get("/api/auth/me", headers=bearer).json()["username"] == "ui-token-viewer"

    page.reload()  # the value is not shown again
    expect(page.locator("#token-rows tr", has_text="laptop script")).to_have_count(1)
    assert token not in page.content()

    page.locator("#token-rows tr", has_text="laptop script").locator("button.token-revoke").click()
    expect(page.locator("#token-rows tr")).to_have_count(0)
    expect(page.locator("#tokens-empty")).to_be_visible()
    assert stack.anonymous.get("/api/auth/me", headers=bearer).status_code == 401
    assert errors == []
    page.close()


def test_a_reset_password_must_be_changed_at_the_next_login(browser, sqlite_stack):
    stack = sqlite_stack
    username, _ = stack.add_user("pw-user", "reviewer")
    admin, errors = signed_in(browser, stack)
    admin.goto(f"{stack.base_url}/admin")
    reset = admin.locator("#reset-password")
    reset.locator("select[name=user]").select_option(label=username)
    reset.locator("input[name=password]").fill("temporary-pass-1")
    reset.locator("button[type=submit]").click()
    expect(admin.locator("#users-status")).to_contain_text("must be chosen at the next login")
    user = next(u for u in stack.http.get("/api/users").json() if u["username"] == username)
    assert user["must_change_password"] is True

    page = browser.new_page(viewport={"width": 1280, "height": 900})
    page.on("pageerror", lambda exc: errors.append(str(exc)))
    stack.login(page, username, "temporary-pass-1")
    expect(page.locator("#must-change")).to_be_visible()  # sent to /account first
    page.goto(f"{stack.base_url}/experiments")
    page.wait_for_url("**/account?must_change=1#password")
    blocked = page.request.get(f"{stack.base_url}/api/runs")
    assert blocked.status == 403 and "choose a new one first" in blocked.json()["detail"]
    form = page.locator("#change-password")
    form.locator("input[name=current_password]").fill("not-my-password")
    form.locator("input[name=new_password]").fill("brand-new-pass-2")
    form.locator("input[name=repeat]").fill("brand-new-pass-2")
    form.locator("button[type=submit]").click()
    expect(page.locator("#password-error")).to_contain_text("current_password: that is not your current password")
    form.locator("input[name=current_password]").fill("temporary-pass-1")
    form.locator("button[type=submit]").click()
    expect(page.locator("#password-status")).to_contain_text("Password changed")
    page.goto(f"{stack.base_url}/")  # this browser stays signed in and may go anywhere again
    expect(page.locator("#nav-runs")).to_be_visible()
    assert page.request.get(f"{stack.base_url}/api/runs").status == 200
    with pytest.raises(AssertionError):
        stack.client(username, "temporary-pass-1")  # the old password no longer signs in
    stack.client(username, "brand-new-pass-2").close()
    assert errors == []
