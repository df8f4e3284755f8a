"""The browser pages follow the roles: /admin for admins only, /account for everyone signed in,
and a viewer's pages offer no control the server would refuse (over real HTTP, live embedded stack)."""

from __future__ import annotations

import re

import pytest

HTML = {"Accept": "text/html"}


@pytest.fixture(scope="module")
def people(sqlite_stack):
    stack = sqlite_stack
    return {
        "viewer": stack.client(*stack.add_user("pages-viewer", "viewer")),
        "reviewer": stack.client(*stack.add_user("pages-reviewer", "reviewer")),
        "admin": stack.client(*stack.admin),
    }


def test_admin_page_lists_users_and_redacts_the_settings(sqlite_stack, people):
    page = people["admin"].get("/admin", headers=HTML)
    assert page.status_code == 200
    rows = dict(re.findall(r'data-username="([^"]+)".*?<td class="user-state">(\w+)</td>', page.text, re.S))
    assert rows["pages-viewer"] == "active" and rows["admin"] == "active"
    assert re.search(r'data-username="pages-reviewer".*?<option value="reviewer" selected>', page.text, re.S)
    # the server runs with LEARNINGFLOW_ADMIN_PASSWORD set: the page says it is set, never what it is
    assert sqlite_stack.env["LEARNINGFLOW_ADMIN_PASSWORD"] not in page.text
    assert re.search(r'data-setting="admin_password"><code>\*\*\*</code>', page.text)
    assert f"sqlite:///{sqlite_stack.env['LEARNINGFLOW_DATA_DIR']}/learningflow.db" in page.text
    assert 'href="/admin"' in page.text


def test_only_admins_open_the_admin_page(sqlite_stack, people):
    for role in ("viewer", "reviewer"):
        refused = people[role].get("/admin", headers=HTML)
        assert refused.status_code == 403 and "Not allowed" in refused.text
        assert "this needs the admin role" in refused.text and "admin_password" not in refused.text
        assert (
            people[role]
            .get("/admin", headers={"Accept": "application/json"})
            .json()["detail"]
            .startswith("this needs the admin role")
        )
        home = people[role].get("/", headers=HTML).text
        assert 'href="/admin"' not in home and 'href="/account"' in home
    anonymous = sqlite_stack.anonymous.get("/admin", headers=HTML)
    assert anonymous.status_code == 303 and anonymous.headers["location"] == "/login?next=%2Fadmin"


def test_account_page_lists_own_tokens_only(sqlite_stack, people):
    mine = people["viewer"].post("/api/auth/tokens", json={"name": "viewer-script"}).json()
    people["reviewer"].post("/api/auth/tokens", json={"name": "reviewer-script"}).raise_for_status()
    page = people["viewer"].get("/account", headers=HTML)
    assert page.status_code == 200
    assert 'class="token-name">viewer-script<' in page.text and "reviewer-script" not in page.text
    assert mine["token"] not in page.text
    assert sqlite_stack.anonymous.get("/account", headers=HTML).status_code == 303


def test_a_viewer_sees_no_controls_a_reviewer_does(sqlite_stack, people):
    stack = sqlite_stack
    run = stack.http.post("/api/runs", json={"name": "role pages", "total_episodes": 2, "stage_episodes": 2}).json()
    proposal = stack.wait_for(
        lambda: (p := stack.run(run["id"])["latest_proposal"]) and p["status"] == "pending" and p, what="proposal"
    )
    stack.wait_state(run["id"], "awaiting_review")
    viewer = {
        path: people["viewer"].get(path, headers=HTML).text
        for path in ("/", f"/runs/{run['id']}", f"/proposals/{proposal['id']}")
    }
    reviewer = {path: people["reviewer"].get(path, headers=HTML).text for path in viewer}
    assert 'id="new-run"' not in viewer["/"] and 'id="viewer-note"' in viewer["/"]
    assert 'id="new-run"' in reviewer["/"] and 'id="viewer-note"' not in reviewer["/"]
    for path in (f"/runs/{run['id']}", f"/proposals/{proposal['id']}"):
        assert 'id="approve"' not in viewer[path] and 'id="reject"' not in viewer[path]
        assert "Signed in as a viewer: you can read but not decide" in viewer[path]
        assert 'data-actionable="false"' in viewer[path]
        assert 'id="approve"' in reviewer[path] and 'id="reject"' in reviewer[path]
        assert "Signed in as a viewer" not in reviewer[path]
    run_page = f"/runs/{run['id']}"
    assert re.search(r'<div class="controls" id="run-controls"\s+hidden>', viewer[run_page])
    assert re.search(r'<form id="evaluate-form"[^>]*\shidden>', viewer[run_page])
    assert not re.search(r'id="run-controls"\s+hidden', reviewer[run_page])
    assert not re.search(r'<form id="evaluate-form"[^>]*\shidden>', reviewer[run_page])
    panel = people["viewer"].get(f"/runs/{run['id']}/proposal-panel", headers=HTML).text
    assert 'id="approve"' not in panel and "you can read but not decide" in panel
    # hiding is a courtesy: the server still refuses the viewer
    assert people["viewer"].post(f"/api/proposals/{proposal['id']}/approve", json={}).status_code == 403
    assert people["viewer"].post(f"/api/runs/{run['id']}/control", json={"action": "pause"}).status_code == 403
