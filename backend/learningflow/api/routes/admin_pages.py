"""Account pages: /admin (users, and the effective settings with secrets redacted) and /account (own API tokens).

The pages only render; every change goes through the JSON API (/api/users, /api/auth/tokens) from admin.js.
Who may open them is decided by `auth.policy` like everywhere else (/admin is an admin path).
"""

from __future__ import annotations

import os

from fastapi import APIRouter, Request
from fastapi.responses import HTMLResponse
from pydantic import BaseModel, ValidationError
from pydantic_settings import SettingsError

from learningflow.agents.providers.settings import LLMSettings
from learningflow.api.deps import PrincipalDep, SessionDep
from learningflow.api.routes.auth import list_tokens
from learningflow.api.routes.users import list_users
from learningflow.api.templating import templates
from learningflow.auth.settings import AuthSettings, get_auth_settings
from learningflow.leases import LeaseSettings, lease_settings
from learningflow.redact import redact
from learningflow.settings import Settings, get_settings
from learningflow.store.models import Role

router = APIRouter(include_in_schema=False)


def _section(title: str, source: str, model: BaseModel | None, error: str = "", extra: dict | None = None) -> dict:
    return {
        "title": title,
        "source": source,
        "rows": {**redact(model), **redact(extra or {})} if model else {},
        "error": error,
    }


def load_llm_settings() -> tuple[LLMSettings | None, str]:
    """The LLM settings as an agent call would build them, or the reason they cannot be built."""
    try:
        return LLMSettings(), ""
    except ValidationError as exc:  # the settings hide their input in errors: no key can leak here
        return None, "; ".join(err["msg"] for err in exc.errors())
    except SettingsError as exc:  # a value that does not parse (e.g. bad JSON); the message names the field only
        return None, str(exc)


def settings_sections(
    server: Settings, auth: AuthSettings, llm: LLMSettings | None, leases: LeaseSettings, llm_error: str = ""
) -> list[dict]:
    """Every settings object the server runs with, redacted, one section each (the page shows them read-only)."""
    key_var = llm.api_key_env if llm else None
    return [
        _section(
            "Server",
            "LEARNINGFLOW_*, DATABASE_URL, REDIS_URL",
            server,
            extra={"database (effective)": server.resolved_database_url()},
        ),
        _section("Accounts and sessions", "LEARNINGFLOW_*", auth),
        _section(
            "LLM connection",
            "LEARNINGFLOW_LLM_*",
            llm,
            llm_error,
            extra={"api_key": os.environ.get(key_var) if key_var else None},
        ),
        _section("Stage leases", "LEARNINGFLOW_*", leases),
    ]


@router.get("/admin", response_class=HTMLResponse)
def admin_page(request: Request, session: SessionDep, principal: PrincipalDep):
    """Users and the effective settings (read-only, secrets redacted); admins only (auth.policy)."""
    users = list_users(session)
    llm, llm_error = load_llm_settings()
    sections = settings_sections(get_settings(), get_auth_settings(), llm, lease_settings(), llm_error)
    return templates.TemplateResponse(
        request,
        "admin.html",
        {"users": users, "roles": [r.value for r in Role], "me": principal.user_id, "sections": sections},
    )


@router.get("/account", response_class=HTMLResponse)
def account_page(request: Request, session: SessionDep, principal: PrincipalDep):
    """The caller's own password (change it) and API tokens (create, revoke)."""
    context = {"tokens": list_tokens(principal, session), "must_change": principal.must_change_password}
    return templates.TemplateResponse(request, "account.html", context)
