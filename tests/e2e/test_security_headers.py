"""Every page carries the hardening headers and meets its Content-Security-Policy in a real browser: charts,
diff views, the editor and the live stream run with no violation and no page error."""

from __future__ import annotations

import pytest
from playwright.sync_api import expect

pytestmark = pytest.mark.browser

WATCH = """
window.__csp = [];
document.addEventListener("securitypolicyviolation",
  (e) => window.__csp.push(`${e.violatedDirective} ${e.blockedURI}`));
"""


@pytest.fixture(scope="module")
def trained(sqlite_stack):
    """A run with one trained stage (charts have episodes) and its next proposal pending."""
    stack = sqlite_stack
    run = stack.http.post("/api/runs", json={"name": "csp run", "total_episodes": 4, "stage_episodes": 2}).json()
    first = stack.wait_for(lambda: (p := stack.run(run["id"])["latest_proposal"]) and p, what="a proposal")
    stack.http.post(f"/api/proposals/{first['id']}/approve", json={}).raise_for_status()
    stack.wait_for(
        lambda: (r := stack.run(run["id"]))["stages_done"] == 1 and r["state"] == "awaiting_review", what="stage 0"
    )
    return run["id"], stack.run(run["id"])["latest_proposal"]["id"]


def test_every_page_meets_its_content_security_policy(browser, sqlite_stack, trained):
    stack = sqlite_stack
    run_id, proposal_id = trained
    headers = stack.http.get(f"/runs/{run_id}").headers
    assert "script-src 'self'" in headers["content-security-policy"]
    assert "frame-ancestors 'none'" in headers["content-security-policy"]
    assert (headers["x-content-type-options"], headers["x-frame-options"]) == ("nosniff", "DENY")
    assert headers["referrer-policy"] == "same-origin"
    assert "content-security-policy" in stack.http.get("/api/runs").headers  # JSON answers carry them too

    page = browser.new_page(viewport={"width": 1280, "height": 900})
    errors: list[str] = []
    page.on("pageerror", lambda exc: errors.append(str(exc)))
    page.add_init_script(WATCH)
    page.goto(stack.base_url + "/login")
    assert page.evaluate("window.__csp") == []
    stack.login(page)
    checks = {
        "/": "table.runs",
        f"/runs/{run_id}": "#chart-outcomes .main-svg",
        f"/proposals/{proposal_id}": "#reward-diff .cm-mergeView",
        f"/compare?runs={run_id}": ".main-svg",
        "/account": "main",
        "/admin": "main",
    }
    for path, drawn in checks.items():
        page.goto(stack.base_url + path)
        expect(page.locator(drawn).first).to_be_visible(timeout=30_000)
        if path.startswith("/runs/"):
            expect(page.locator("#live-status")).to_have_text("live", timeout=20_000)
        if path.startswith("/proposals/"):
            page.locator("#edit").click()  # the CodeMirror editor mounts its own styles
            expect(page.locator("#editor .cm-editor")).to_be_visible()
        assert page.evaluate("window.__csp") == [], f"{path}: CSP violations"
    assert errors == []
    # The watcher sees a violation when there is one: an inline script is refused and reported.
    page.evaluate("() => { const s = document.createElement('script'); s.textContent = 'window.__ran = 1';"
                  " document.body.appendChild(s); }")  # fmt: skip
    page.wait_for_function("window.__csp.length > 0", timeout=10_000)  # reported asynchronously
    assert page.evaluate("window.__ran") is None
    assert any(v.startswith("script-src") for v in page.evaluate("window.__csp"))
    page.close()
