"""Page routes answer errors as pages a person can read (404, 422 naming what to fix), in a real browser;
the JSON routes keep answering JSON."""

from __future__ import annotations

import pytest
from playwright.sync_api import expect

pytestmark = pytest.mark.browser


@pytest.mark.parametrize(
    ("path", "status", "words"),
    [
        ("/runs/999999", 404, "run 999999 does not exist"),
        ("/proposals/999999", 404, "proposal 999999 does not exist"),
        ("/no/such/page", 404, "/no/such/page: Not Found"),
        ("/runs/abc", 422, "run_id: Input should be a valid integer"),
        ("/compare?runs=x", 422, "runs: Input should be a valid integer"),
    ],
)
def test_page_errors_are_pages(browser, sqlite_stack, path, status, words):
    page = browser.new_page()
    sqlite_stack.login(page)
    response = page.goto(sqlite_stack.base_url + path)
    assert response.status == status and response.headers["content-type"].startswith("text/html")
    expect(page.locator("#error-page")).to_contain_text(words)
    expect(page.get_by_role("link", name="Back to the runs")).to_be_visible()
    page.close()


def test_json_routes_keep_json(sqlite_stack):
    missing = sqlite_stack.http.get("/api/runs/999999", headers={"Accept": "text/html"})
    assert missing.status_code == 404 and missing.json() == {"detail": "run 999999 does not exist"}
    bad = sqlite_stack.http.get("/api/runs/abc")
    assert bad.status_code == 422 and bad.json()["detail"][0]["loc"] == ["path", "run_id"]
