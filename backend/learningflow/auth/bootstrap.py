"""The first admin: created once, with LEARNINGFLOW_ADMIN_PASSWORD or a random password printed once."""

from __future__ import annotations

import secrets
from collections.abc import Callable

from sqlmodel import select

from learningflow.auth.service import create_user
from learningflow.auth.settings import get_auth_settings
from learningflow.store.db import session_scope
from learningflow.store.models import Role, User


def ensure_first_admin(say: Callable[[str], None] = print, require_configured: bool = False) -> bool:
    """Create the admin account if there is no user at all; True if one was created.

    With `require_configured` (deployments) a missing LEARNINGFLOW_ADMIN_PASSWORD is an error
    instead of a random password.
    """
    settings = get_auth_settings()
    with session_scope() as session:
        if session.exec(select(User.id)).first() is not None:
            return False
        password = settings.admin_password.get_secret_value()
        generated = not password
        if generated and require_configured:
            raise SystemExit("no user exists yet: set LEARNINGFLOW_ADMIN_PASSWORD for the first admin account")
        password = password or secrets.token_urlsafe(12)
        create_user(session, settings.admin_username, password, Role.admin)
    if generated:  # shown once, here; only its hash is stored
        say(f"Created the first admin account: user {settings.admin_username!r}, password {password}")
        say("  (shown only now; change it after logging in, or set LEARNINGFLOW_ADMIN_PASSWORD next time)")
    else:
        say(f"Created the first admin account {settings.admin_username!r} with LEARNINGFLOW_ADMIN_PASSWORD")
    return True
