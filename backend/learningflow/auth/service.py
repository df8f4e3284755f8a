"""Accounts in the database: create users, check passwords, open and resolve sessions and API tokens.

Secrets handed to a client (session cookie, API token) are random; only their SHA-256 is stored.
"""

from __future__ import annotations

import hashlib
import hmac
import secrets
from dataclasses import dataclass
from datetime import UTC, datetime, timedelta

from sqlmodel import Session, select

from learningflow.auth.passwords import DUMMY_HASH, MAX_LENGTH, MIN_LENGTH, hash_password, needs_rehash
from learningflow.auth.passwords import verify_password as _verify
from learningflow.auth.settings import get_auth_settings, secret_key
from learningflow.store.models import ApiToken, Role, User, WebSession, utcnow

TOKEN_PREFIX = "lf_"


class AccountError(ValueError):
    """A request about accounts that cannot be carried out; the message says what to fix."""


@dataclass(frozen=True)
class Principal:
    """Who is calling, and how they proved it (a browser cookie needs CSRF checks, a bearer token not)."""

    user_id: int
    username: str
    role: str
    via: str  # "session" or "token"
    session_token: str = ""
    must_change_password: bool = False  # an admin reset it: everything but choosing a new one waits


def digest(secret: str) -> str:
    return hashlib.sha256(secret.encode()).hexdigest()


def check_password_rules(password: str) -> None:
    if not MIN_LENGTH <= len(password) <= MAX_LENGTH:
        raise AccountError(f"password must have {MIN_LENGTH} to {MAX_LENGTH} characters")


def create_user(session: Session, username: str, password: str, role: Role | str = Role.viewer) -> User:
    username = username.strip()
    if not username or len(username) > 64:
        raise AccountError("username must have 1 to 64 characters")
    if session.exec(select(User).where(User.username == username)).first():
        raise AccountError(f"user {username!r} already exists")
    check_password_rules(password)
    user = User(username=username, password_hash=hash_password(password), role=Role(role))
    session.add(user)
    session.flush()
    return user


def set_password(session: Session, user: User, password: str) -> None:
    check_password_rules(password)
    user.password_hash = hash_password(password)
    session.add(user)
    for row in session.exec(select(WebSession).where(WebSession.user_id == user.id)).all():
        session.delete(row)  # a new password logs every browser out


def change_own_password(session: Session, user: User, current: str, new: str) -> None:
    """A user's own change: the current password must match, the new one must follow the rules and differ."""
    if not _verify(user.password_hash, current):
        raise AccountError("current_password: that is not your current password")
    if new == current:
        raise AccountError("new_password: choose a password different from the current one")
    set_password(session, user, new)
    user.must_change_password = False
    session.add(user)


def authenticate(session: Session, username: str, password: str) -> User | None:
    """The enabled user with this password, else None (same work whether or not the name exists)."""
    user = session.exec(select(User).where(User.username == username)).first()
    if user is None or user.disabled:
        _verify(DUMMY_HASH, password)
        return None
    if not _verify(user.password_hash, password):
        return None
    if needs_rehash(user.password_hash):
        user.password_hash = hash_password(password)
        session.add(user)
    return user


def open_session(session: Session, user: User) -> str:
    """A new browser session; returns the cookie value."""
    token = secrets.token_urlsafe(32)
    hours = get_auth_settings().session_hours
    session.add(WebSession(user_id=user.id, token_hash=digest(token), expires_at=utcnow() + timedelta(hours=hours)))
    return token


def close_session(session: Session, token: str) -> None:
    row = session.exec(select(WebSession).where(WebSession.token_hash == digest(token))).first()
    if row is not None:
        session.delete(row)


def _aware(moment: datetime) -> datetime:
    return moment if moment.tzinfo else moment.replace(tzinfo=UTC)


def resolve_session(session: Session, token: str) -> Principal | None:
    row = session.exec(select(WebSession).where(WebSession.token_hash == digest(token))).first()
    if row is None or _aware(row.expires_at) < utcnow():
        return None
    user = session.get(User, row.user_id)
    if user is None or user.disabled:
        return None
    return Principal(user.id, user.username, user.role, "session", token, user.must_change_password)


def create_token(session: Session, user: User, name: str) -> tuple[ApiToken, str]:
    """A new API token; the plain value is returned once and never stored."""
    plain = TOKEN_PREFIX + secrets.token_urlsafe(32)
    row = ApiToken(user_id=user.id, name=name, token_hash=digest(plain))
    session.add(row)
    session.flush()
    return row, plain


def resolve_token(session: Session, plain: str) -> Principal | None:
    row = session.exec(select(ApiToken).where(ApiToken.token_hash == digest(plain))).first()
    if row is None or row.revoked:
        return None
    user = session.get(User, row.user_id)
    if user is None or user.disabled:
        return None
    return Principal(user.id, user.username, user.role, "token", must_change_password=user.must_change_password)


def csrf_token(session_token: str) -> str:
    """The CSRF token bound to one browser session (HMAC with the secret key)."""
    return hmac.new(secret_key(), b"csrf:" + session_token.encode(), hashlib.sha256).hexdigest()


def csrf_matches(session_token: str, presented: str) -> bool:
    return bool(presented) and hmac.compare_digest(csrf_token(session_token), presented)
