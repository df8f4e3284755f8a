"""Accounts without a web server: password hashing, the access policy, the login limiter, the first admin."""

from __future__ import annotations

import stat

from learningflow.auth import policy
from learningflow.auth.passwords import hash_password, verify_password
from learningflow.auth.ratelimit import LoginLimiter
from learningflow.store.models import Role
from sqlmodel import select


def test_passwords_are_argon2id_and_verify():
    hashed = hash_password("correct horse")
    assert hashed.startswith("$argon2id$") and "correct horse" not in hashed
    assert verify_password(hashed, "correct horse")
    assert not verify_password(hashed, "wrong horse")
    assert not verify_password("not a hash", "correct horse")
    assert not verify_password(hashed, "x" * 10_000)


def test_policy_defaults_protect_routes_nobody_listed():
    assert policy.required_role("GET", "/some/new/page") == Role.viewer
    assert policy.required_role("POST", "/api/some/new/action") == Role.reviewer
    assert policy.required_role("DELETE", "/api/users/3") == Role.admin
    assert policy.required_role("GET", "/api/users") == Role.admin
    assert policy.required_role("GET", "/api/usersx") == Role.viewer  # a prefix is a path segment, not a string
    assert policy.required_role("POST", "/login") is None
    assert policy.required_role("DELETE", "/api/auth/tokens/4") == Role.viewer
    assert not policy.allows("viewer", Role.reviewer) and policy.allows("admin", Role.reviewer)


def test_login_limiter_counts_failures_per_client_and_user():
    limiter = LoginLimiter(limit=2, window_s=60)
    limiter.failed("1.2.3.4", "Alice")
    assert limiter.retry_after("1.2.3.4", "alice") == 0
    limiter.failed("1.2.3.4", "alice")
    assert 0 < limiter.retry_after("1.2.3.4", "alice") <= 60
    assert limiter.retry_after("5.6.7.8", "alice") == 0  # another client is not blocked
    limiter.succeeded("1.2.3.4", "alice")
    assert limiter.retry_after("1.2.3.4", "alice") == 0


def test_login_limiter_also_counts_failures_per_account_from_any_client():
    limiter = LoginLimiter(limit=2, window_s=60, account_limit=3)
    for client in ("10.0.0.1", "10.0.0.2", "10.0.0.3"):  # one failure each: no client reaches its limit
        limiter.failed(client, "bob")
    assert 0 < limiter.retry_after("10.0.0.9", "bob") <= 60  # a fresh client meets the account's limit
    assert limiter.retry_after("10.0.0.9", "carol") == 0


def test_forwarded_headers_are_believed_only_from_configured_proxies(monkeypatch):
    from learningflow.auth.settings import get_auth_settings
    from learningflow.cli.embedded import server_command

    monkeypatch.delenv("LEARNINGFLOW_TRUSTED_PROXIES", raising=False)
    get_auth_settings.cache_clear()
    assert "--no-proxy-headers" in server_command("127.0.0.1", 8000)
    monkeypatch.setenv("LEARNINGFLOW_TRUSTED_PROXIES", "10.0.0.5")
    get_auth_settings.cache_clear()
    command = server_command("127.0.0.1", 8000)
    assert "--proxy-headers" in command and "--forwarded-allow-ips=10.0.0.5" in command
    get_auth_settings.cache_clear()


def test_first_admin_gets_a_random_password_printed_once(data_dir, monkeypatch):
    from learningflow.auth.bootstrap import ensure_first_admin
    from learningflow.auth.service import authenticate
    from learningflow.auth.settings import get_auth_settings, secret_key
    from learningflow.store.db import session_scope
    from learningflow.store.models import User

    monkeypatch.delenv("LEARNINGFLOW_ADMIN_PASSWORD", raising=False)
    monkeypatch.delenv("LEARNINGFLOW_SECRET_KEY", raising=False)
    get_auth_settings.cache_clear()
    said: list[str] = []
    assert ensure_first_admin(said.append)
    password = said[0].rsplit(" ", 1)[1]
    assert not ensure_first_admin(said.append) and len(said) == 2  # nothing printed the second time
    with session_scope() as session:
        user = authenticate(session, "admin", password)
        assert user is not None and user.role == Role.admin
        assert password not in session.exec(select(User.password_hash)).one()
    key = secret_key()
    assert len(key) >= 32 and secret_key() == key
    assert stat.S_IMODE((data_dir / "secret_key").stat().st_mode) == 0o600
    get_auth_settings.cache_clear()


def test_a_deployment_without_admin_password_refuses_to_start(data_dir, monkeypatch):
    import pytest
    from learningflow.auth.bootstrap import ensure_first_admin
    from learningflow.auth.settings import get_auth_settings

    monkeypatch.delenv("LEARNINGFLOW_ADMIN_PASSWORD", raising=False)
    get_auth_settings.cache_clear()
    with pytest.raises(SystemExit, match="LEARNINGFLOW_ADMIN_PASSWORD"):
        ensure_first_admin(print, require_configured=True)
    get_auth_settings.cache_clear()
