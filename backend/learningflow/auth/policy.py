"""Which role each request needs: public, or the least role; reads need viewer, writes reviewer, admin paths admin.

The default comes from the HTTP method, so a new route is protected without anyone remembering to.
Rules match the concrete request path (what the router matched), not a route's declared template.
"""

from __future__ import annotations

from learningflow.store.models import Role

RANK = {Role.viewer: 1, Role.reviewer: 2, Role.admin: 3}
SAFE_METHODS = frozenset({"GET", "HEAD", "OPTIONS"})

PUBLIC_PATHS = frozenset({"/health", "/login"})
PUBLIC_PREFIXES = ("/static/",)
ADMIN_PATHS = ("/api/users", "/admin")  # the path itself and everything below it
# Writes any signed-in account may do to itself: sign out, create and revoke its own API tokens, change its password.
SELF_SERVICE = {"POST": ("/logout", "/api/auth/tokens", "/api/auth/password"), "DELETE": ("/api/auth/tokens/",)}
# What an account whose password an admin reset may still do: choose a new one (and read the page for it).
CHANGE_PASSWORD_PATHS = frozenset({"/account", "/api/auth/password", "/api/auth/me", "/logout"})


def _under(path: str, roots: tuple[str, ...]) -> bool:
    return any(path == root or path.startswith(root.rstrip("/") + "/") for root in roots)


def required_role(method: str, path: str) -> Role | None:
    """None for a public request, else the least role that may send `method` to `path`."""
    if path in PUBLIC_PATHS or path.startswith(PUBLIC_PREFIXES):
        return None
    if _under(path, ADMIN_PATHS):
        return Role.admin
    if method in SAFE_METHODS:
        return Role.viewer
    own = SELF_SERVICE.get(method, ())
    if path in own or any(p.endswith("/") and path.startswith(p) for p in own):
        return Role.viewer
    return Role.reviewer


def allows(role: str, needed: Role) -> bool:
    return RANK.get(Role(role), 0) >= RANK[needed]
