"""Who may do what, over real HTTP against the live embedded stack.

The matrix walks the app's own route table, so a route added later is checked without anyone listing it.
"""

from __future__ import annotations

import re

import pytest
from learningflow.api.app import create_app

ROLES = ("anonymous", "viewer", "reviewer", "admin")
RANK = {"anonymous": 0, "viewer": 1, "reviewer": 2, "admin": 3}
# The intended access rules, written down independently of learningflow.auth.policy.
PUBLIC = {("GET", "/health"), ("GET", "/login"), ("POST", "/login")}
OWN_ACCOUNT_WRITES = {
    ("POST", "/logout"),
    ("POST", "/api/auth/tokens"),
    ("DELETE", "/api/auth/tokens/{token_id}"),
    ("POST", "/api/auth/password"),
}


def app_routes() -> list[tuple[str, str]]:
    """Every (method, path template) the app serves, from its route table (included routers flattened)."""
    found = set()

    def walk(routes):
        for route in routes:
            if hasattr(route, "effective_route_contexts"):
                for ctx in route.effective_route_contexts():
                    found.update((m, ctx.path_format) for m in ctx.methods or ())
            elif getattr(route, "methods", None):
                found.update((m, route.path) for m in route.methods)

    walk(create_app().router.routes)
    return sorted((m, p) for m, p in found if m != "HEAD")


def needed(method: str, path: str) -> int:
    if (method, path) in PUBLIC:
        return 0
    if path.startswith(("/api/users", "/admin")):
        return RANK["admin"]
    if method == "GET" or (method, path) in OWN_ACCOUNT_WRITES:
        return RANK["viewer"]
    return RANK["reviewer"]


def concrete(path: str) -> str:
    return re.sub(r"\{(\w+)(:\w+)?\}", lambda m: "999999" if m.group(1).endswith(("id", "index")) else "x", path)


@pytest.fixture
def clients(sqlite_stack):
    """Fresh browser-like sessions per test (the matrix signs them out at the end)."""
    stack = sqlite_stack
    out = {"anonymous": stack.anonymous, "admin": stack.client(*stack.admin)}
    for role in ("viewer", "reviewer"):
        out[role] = stack.client(*stack.add_user(f"matrix-{role}", role))
    return out


def _send(client, method: str, path: str):
    url = concrete(path)
    if method in {"GET", "DELETE"}:
        return client.request(method, url, headers={"Accept": "text/html,application/json"})
    if path.startswith("/api/"):  # an invalid body: an allowed caller gets 422, nothing is created
        return client.request(method, url, json={"__probe__": True})
    return client.request(method, url, data={"__probe__": "1", "total_episodes": "-1", "stage_episodes": "-1"})


def test_route_table_is_seen():
    routes = app_routes()
    assert ("POST", "/api/proposals/{proposal_id}/approve") in routes
    assert ("GET", "/api/users") in routes and ("GET", "/openapi.json") in routes
    assert ("GET", "/admin") in routes and ("GET", "/account") in routes
    assert len(routes) >= 20


def test_every_route_for_every_role(clients):
    routes = sorted(app_routes(), key=lambda r: r == ("POST", "/logout"))  # signing out goes last
    problems = []
    for method, path in routes:
        for role in ROLES:
            response = _send(clients[role], method, path)
            allowed = RANK[role] >= needed(method, path)
            status = response.status_code
            if status >= 500:
                problems.append(f"{role} {method} {path}: {status}")
            elif (method, path) == ("POST", "/login"):  # public; our probe is a failed login
                if status != 401 or "wrong username or password" not in response.text:
                    problems.append(f"{role} POST /login: {status}, expected the login page with an error")
            elif allowed and status in {401, 403}:
                problems.append(f"{role} {method} {path}: refused with {status} {response.text[:120]}")
            elif not allowed and role == "anonymous":
                to_login = status == 303 and response.headers["location"].startswith("/login")
                if not (status == 401 or (to_login and method == "GET" and not path.startswith("/api/"))):
                    problems.append(f"anonymous {method} {path}: {status}, expected 401 or a redirect to /login")
            elif not allowed and status != 403:
                problems.append(f"{role} {method} {path}: {status}, expected 403")
    assert problems == []


def test_anonymous_sees_only_the_login_page_and_health(sqlite_stack):
    anon = sqlite_stack.anonymous
    sqlite_stack.http.post("/api/runs", json={"name": "secret run name", "total_episodes": 2, "stage_episodes": 2})
    home = anon.get("/", follow_redirects=True)
    assert home.url.path == "/login" and "Sign in" in home.text and "secret run name" not in home.text
    assert anon.get("/health").json()["status"] == "ok"
    for path in ("/api/runs", "/api/runs/1", "/api/runs/1/events", "/api/scenarios"):
        assert anon.get(path).status_code == 401
    assert anon.get("/openapi.json").status_code == 303
    assert anon.get("/docs").status_code == 404 and anon.get("/redoc").status_code == 404


def test_viewer_cannot_approve_and_a_reviewer_decision_records_who(sqlite_stack, clients):
    stack = sqlite_stack
    run = stack.http.post("/api/runs", json={"name": "review rights", "total_episodes": 2, "stage_episodes": 2}).json()
    proposal = stack.wait_for(
        lambda: (p := stack.run(run["id"])["latest_proposal"]) and p["status"] == "pending" and p, what="proposal"
    )
    refused = clients["viewer"].post(f"/api/proposals/{proposal['id']}/approve", json={})
    assert refused.status_code == 403 and "reviewer" in refused.json()["detail"]
    assert clients["viewer"].post(f"/api/proposals/{proposal['id']}/reject", json={"comment": "no"}).status_code == 403
    assert stack.run(run["id"])["latest_proposal"]["status"] == "pending"
    assert stack.run(run["id"])["decisions"] == []
    assert clients["reviewer"].post(f"/api/proposals/{proposal['id']}/approve", json={}).status_code == 200
    assert [d["actor"] for d in stack.run(run["id"])["decisions"]] == ["matrix-reviewer"]


def test_csrf_is_required_for_cookie_sessions(sqlite_stack):
    reviewer = sqlite_stack.client(*sqlite_stack.add_user("csrf-reviewer", "reviewer"))
    token = reviewer.headers.pop("X-CSRF-Token")
    missing = reviewer.post("/api/runs", json={"__probe__": True})
    assert missing.status_code == 403 and "CSRF" in missing.json()["detail"]
    wrong = reviewer.post("/api/runs", json={"__probe__": True}, headers={"X-CSRF-Token": "0" * 64})
    assert wrong.status_code == 403
    assert reviewer.post("/api/runs", json={"__probe__": True}, headers={"X-CSRF-Token": token}).status_code == 422
    form = reviewer.post("/runs", data={"csrf_token": token, "total_episodes": "-1"})
    assert form.status_code == 422  # a form carries the token as a field
    evil = reviewer.post(
        "/api/runs", json={"__probe__": True}, headers={"X-CSRF-Token": token, "Origin": "http://evil.example"}
    )
    assert evil.status_code == 403 and "cross-origin" in evil.json()["detail"]


def test_session_cookie_flags(sqlite_stack):
    import httpx

    creds = sqlite_stack.add_user("cookie-viewer", "viewer")
    # No proxy is configured (LEARNINGFLOW_TRUSTED_PROXIES): a client's own X-Forwarded-Proto changes nothing.
    for headers, secure in (({}, False), ({"X-Forwarded-Proto": "https"}, False)):
        form = {"username": creds[0], "password": creds[1]}
        response = httpx.post(sqlite_stack.base_url + "/login", data=form, headers=headers)
        assert response.status_code == 303
        cookies = {c.split("=", 1)[0]: c.lower() for c in response.headers.get_list("set-cookie")}
        assert "httponly" in cookies["lf_session"] and "samesite=lax" in cookies["lf_session"]
        assert "httponly" not in cookies["lf_csrf"] and "samesite=strict" in cookies["lf_csrf"]
        assert ("; secure" in cookies["lf_session"]) is secure


def test_login_is_rate_limited(sqlite_stack):
    username, password = sqlite_stack.add_user("limited-user", "viewer")
    anon = sqlite_stack.anonymous
    for _ in range(5):
        assert anon.post("/login", data={"username": username, "password": "wrong-password"}).status_code == 401
    blocked = anon.post("/login", data={"username": username, "password": password})
    assert blocked.status_code == 429 and int(blocked.headers["retry-after"]) > 0
    assert "too many failed logins" in blocked.text


def test_forged_forwarded_for_headers_do_not_reset_the_login_limit(sqlite_stack):
    """Without a configured proxy, X-Forwarded-For is the client's word: 12 wrong passwords, each 'from'
    another address, are one client's, and the locked-out account cannot log in with a new header."""
    username, password = sqlite_stack.add_user("forwarded-user", "viewer")
    anon = sqlite_stack.anonymous
    statuses = [
        anon.post(
            "/login",
            data={"username": username, "password": "wrong-password"},
            headers={"X-Forwarded-For": f"203.0.113.{i}"},
        ).status_code
        for i in range(12)
    ]
    assert statuses == [401] * 5 + [429] * 7
    fresh = anon.post(
        "/login", data={"username": username, "password": password}, headers={"X-Forwarded-For": "198.51.100.7"}
    )
    assert fresh.status_code == 429


def test_api_tokens_and_logout_and_disabling(sqlite_stack):
    stack = sqlite_stack
    username, password = stack.add_user("token-viewer", "viewer")
    browser = stack.client(username, password)
    created = browser.post("/api/auth/tokens", json={"name": "ci"})
    assert created.status_code == 201
    token = created.json()["token"]
    assert token not in browser.get("/api/auth/tokens").text  # shown once only
    bearer = {"Authorization": f"Bearer {token}"}
    assert stack.anonymous.get("/api/auth/me", headers=bearer).json() == {
        "username": username,
        "role": "viewer",
        "via": "token",
    }
    assert stack.anonymous.post("/api/runs", json={}, headers=bearer).status_code == 403
    assert browser.delete(f"/api/auth/tokens/{created.json()['id']}").status_code == 200
    assert stack.anonymous.get("/api/auth/me", headers=bearer).status_code == 401

    assert browser.post("/logout").status_code == 303
    assert browser.get("/api/auth/me").status_code == 401
    again = stack.client(username, password)
    user = next(u for u in stack.http.get("/api/users").json() if u["username"] == username)
    stack.http.patch(f"/api/users/{user['id']}", json={"disabled": True}).raise_for_status()
    assert again.get("/api/auth/me").status_code == 401
    assert stack.anonymous.post("/login", data={"username": username, "password": password}).status_code == 401


def test_no_password_hash_or_token_reaches_a_response(sqlite_stack):
    listing = sqlite_stack.http.get("/api/users")
    assert "argon2" not in listing.text and "password_hash" not in listing.text and "token_hash" not in listing.text
    assert sqlite_stack.token not in sqlite_stack.http.get("/api/auth/tokens").text
    assert sqlite_stack.admin[1] not in (sqlite_stack.logs / "server.log").read_text()


def test_size_limits_give_clear_errors(sqlite_stack):
    http = sqlite_stack.http
    before = http.get("/api/runs").json()
    long_name = http.post("/api/runs", json={"name": "n" * 201})
    assert long_name.status_code == 422 and "name" in long_name.text and "200" in long_name.text
    huge = http.post(
        "/api/runs", content=b'{"name": "' + b"x" * 1_100_000 + b'"}', headers={"Content-Type": "application/json"}
    )
    assert huge.status_code == 413 and "larger than" in huge.json()["detail"]

    def chunks():  # no Content-Length: the limit must hold on what arrives
        for _ in range(60):
            yield b"x" * 1_000_000

    chunked = http.post("/api/runs", content=chunks(), headers={"Content-Type": "application/json"})
    assert chunked.status_code == 413 and "larger than" in chunked.json()["detail"]
    nul = http.post("/api/runs", json={"name": "a\u0000b"})
    assert nul.status_code == 422 and nul.json()["detail"][0]["loc"][-1] == "name"
    assert "NUL character" in nul.text and "out of range" not in nul.text
    code = http.post("/api/proposals/1/approve", json={"reward_code": "#" * 50_001})
    assert code.status_code == 422 and "reward_code" in code.text
    assert http.get("/api/runs").json() == before
    big_id = http.get("/api/runs/" + "9" * 30)
    assert big_id.status_code == 422 and "out of range" in big_id.text and "at most 2147483647" in big_id.text
