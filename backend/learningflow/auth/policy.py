"""Which role each route needs: public, or the least role; reads need viewer, writes reviewer, admin paths admin.

The default comes from the HTTP method, so a new route is protected without anyone remembering to.
"""

from __future__ import annotations

from learningflow.store.models import Role

RANK = {Role.viewer: 1, Role.reviewer: 2, Role.admin: 3}
SAFE_METHODS = frozenset({"GET", "HEAD", "OPTIONS"})

PUBLIC_PATHS = frozenset({"/health", "/login"})
PUBLIC_PREFIXES = ("/static/",)
ADMIN_PREFIXES = ("/api/users", "/admin")
# Writes any signed-in account may do to itself.
SELF_SERVICE = frozenset({("POST", "/logout"), ("POST", "/api/auth/tokens"), ("DELETE", "/api/auth/tokens/{token_id}")})


def required_role(method: str, path: str) -> Role | None:
    """None for a public route, else the least role that may call `method path` (path as declared)."""
    if path in PUBLIC_PATHS or path.startswith(PUBLIC_PREFIXES):
        return None
    if path.startswith(ADMIN_PREFIXES):
        return Role.admin
    if method in SAFE_METHODS or (method, path) in SELF_SERVICE:
        return Role.viewer
    return Role.reviewer


def allows(role: str, needed: Role) -> bool:
    return RANK.get(Role(role), 0) >= RANK[needed]
