"""Jinja2 templates from `frontend/templates`, with a safe markdown filter for agent analyses and a role check."""

from __future__ import annotations

import hashlib
from functools import lru_cache
from pathlib import Path

from fastapi import Request
from fastapi.templating import Jinja2Templates
from markdown_it import MarkdownIt
from markupsafe import Markup

from learningflow.auth import policy, service
from learningflow.auth.service import Principal
from learningflow.rl.curriculum import Rehearsal
from learningflow.settings import get_settings
from learningflow.store.models import Role

_markdown = MarkdownIt("commonmark", {"html": False})  # raw HTML in agent output is escaped


def template_context(request: Request) -> dict:
    """Jinja context for every page: the signed-in user and the CSRF token for forms."""
    principal = getattr(request.state, "user", None)
    token = service.csrf_token(principal.session_token) if principal and principal.session_token else ""
    return {"current_user": principal, "csrf_token": token}


templates = Jinja2Templates(
    directory=str(get_settings().frontend_dir / "templates"), context_processors=[template_context]
)
templates.env.filters["markdown"] = lambda text: Markup(_markdown.render(text or ""))


def has_role(user: Principal | None, role: str) -> bool:
    """Whether the signed-in `user` holds at least `role`: pages hide controls the server would refuse."""
    return user is not None and policy.allows(user.role, Role(role))


templates.env.globals["has_role"] = has_role


def rehearsal_shares(rehearsal: dict) -> list[tuple[str, float | None]]:
    """Each rehearsed cell of a stored rehearsal with its part of the rehearsed episodes (None for every cell when
    they are drawn uniformly), as `Rehearsal.probabilities` draws them."""
    r = Rehearsal.model_validate(rehearsal)
    return list(zip(r.cells, r.probabilities() if r.weights else (None,) * len(r.cells), strict=True))


templates.env.filters["rehearsal_shares"] = rehearsal_shares


@lru_cache(maxsize=256)
def _content_hash(path: Path, mtime_ns: int) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()[:12]


def asset(name: str) -> str:
    """The URL of a static file with its content hash (`/static/js/run.js?v=1a2b3c4d5e6f`): cached for a year
    by browsers (`static_files.HashedStatic`), and a changed file gets a new URL."""
    path = get_settings().frontend_dir / "static" / name
    return f"/static/{name}?v={_content_hash(path, path.stat().st_mtime_ns)}"


templates.env.globals["asset"] = asset
