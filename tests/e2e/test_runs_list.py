"""The runs list that scales: search, filters, sort, pages (in a real browser), and deleting an ended run with
its checkpoint files; a living run is refused."""

from __future__ import annotations

from pathlib import Path

import pytest
from playwright.sync_api import expect

from tests.support.browser import signed_in_page

pytestmark = pytest.mark.browser


def _run(stack, name: str, **fields) -> dict:
    body = {"name": name, "total_episodes": 2, "stage_episodes": 2, "approval_mode": "auto", **fields}
    return stack.http.post("/api/runs", json=body).raise_for_status().json()


def test_search_filter_pages_and_delete(browser, sqlite_stack):
    stack = sqlite_stack
    done = _run(stack, "zz-list vanilla done", method="vanilla")
    living = _run(stack, "zz-list manual waiting", approval_mode="manual")
    stack.wait_state(done["id"], "done", timeout=180)
    stack.wait_state(living["id"], "awaiting_review", timeout=120)

    api = stack.http.get("/api/runs", params={"q": "ZZ-LIST", "method": "vanilla"})
    assert [r["id"] for r in api.json()] == [done["id"]] and api.headers["x-total-count"] == "1"
    paged = stack.http.get("/api/runs", params={"q": "zz-list", "sort": "name", "page": 2, "per_page": 1})
    assert [r["id"] for r in paged.json()] == [done["id"]] and paged.headers["x-total-count"] == "2"
    assert stack.http.get("/api/runs", params={"state": "flying"}).status_code == 422

    page, errors = signed_in_page(browser, stack, "/?q=zz-list&per_page=1&sort=name")
    expect(page.locator("#runs-count")).to_have_text("2 runs match · page 1 of 2")
    expect(page.locator("#runs-table tbody tr")).to_have_count(1)
    page.locator("#page-next").click()
    expect(page.locator(f"#runs-table tr[data-run-id='{done['id']}']")).to_be_visible()
    page.goto(f"{stack.base_url}/")
    page.fill("#runs-filter input[name=q]", "zz-list")
    page.select_option("#runs-filter select[name=state]", "awaiting_review")
    page.locator("#runs-filter button[type=submit]").click()
    expect(page.locator("#runs-table tbody tr")).to_have_count(1)
    expect(page.locator(f"tr[data-run-id='{living['id']}'] button.run-delete")).to_have_count(0)  # living: no delete
    page.goto(f"{stack.base_url}/?q=nothing-has-this-name")
    expect(page.locator("#runs-empty")).to_contain_text("No run matches these filters")

    checkpoints = Path(stack.env["LEARNINGFLOW_DATA_DIR"]) / "checkpoints" / f"run{done['id']}"
    assert any(checkpoints.glob("*.zip"))
    page.goto(f"{stack.base_url}/?q=zz-list")
    button = page.locator(f"tr[data-run-id='{done['id']}'] button.run-delete")
    button.click()
    expect(button).to_have_text("Confirm delete")  # the first click only arms it
    button.click()
    expect(page.locator(f"tr[data-run-id='{done['id']}']")).to_have_count(0)
    assert stack.http.get(f"/api/runs/{done['id']}").status_code == 404
    assert not checkpoints.exists()
    refused = stack.http.delete(f"/api/runs/{living['id']}")
    assert refused.status_code == 409 and "stop it first" in refused.json()["detail"]
    assert stack.http.get(f"/api/runs/{living['id']}").status_code == 200
    assert errors == []


def test_tags_notes_and_archive(browser, sqlite_stack):
    stack = sqlite_stack
    run = _run(stack, "zz-tags run", approval_mode="manual")
    stack.wait_state(run["id"], "awaiting_review", timeout=120)
    page, errors = signed_in_page(browser, stack, f"/runs/{run['id']}")
    page.locator("#run-notes summary").click()
    page.fill("#annotate-tags", "baseline, dense traffic")
    page.fill("#annotate-notes", "kept for the paper's table")
    page.locator("#annotate-form button[type=submit]").click()
    expect(page.locator("#annotate-status")).to_have_text("saved")
    stored = stack.run(run["id"])
    assert (stored["tags"], stored["notes"], stored["archived"]) == (
        ["baseline", "dense traffic"],
        "kept for the paper's table",
        False,
    )
    page.goto(f"{stack.base_url}/?tag=dense+traffic")
    expect(page.locator("#runs-table tbody tr")).to_have_count(1)
    expect(page.locator(f"tr[data-run-id='{run['id']}'] .tag-badge")).to_have_text(["baseline", "dense traffic"])
    assert [r["id"] for r in stack.http.get("/api/runs", params={"tag": "dense"}).json()] == []  # whole tags only

    archived = stack.http.patch(f"/api/runs/{run['id']}", json={"archived": True}).json()
    assert archived["archived"] and archived["tags"] == ["baseline", "dense traffic"]  # what was left out stays
    assert run["id"] not in [r["id"] for r in stack.http.get("/api/runs").json()]  # hidden by default
    assert run["id"] in [r["id"] for r in stack.http.get("/api/runs", params={"archived": True}).json()]
    long_tag = stack.http.patch(f"/api/runs/{run['id']}", json={"tags": ["x" * 31]})
    assert long_tag.status_code == 422 and long_tag.json()["detail"][0]["loc"][1] == "tags"
    viewer = stack.client(*stack.add_user("tags-viewer", "viewer"))
    assert viewer.patch(f"/api/runs/{run['id']}", json={"notes": "mine"}).status_code == 403
    viewer.close()
    assert stack.run(run["id"])["notes"] == "kept for the paper's table"
    assert errors == []
