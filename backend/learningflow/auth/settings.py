"""Security settings from the environment; the secret key falls back to a private file in the data dir."""

from __future__ import annotations

import os
import secrets
from functools import lru_cache
from pathlib import Path

from pydantic import Field, SecretStr
from pydantic_settings import BaseSettings, SettingsConfigDict

from learningflow.settings import get_settings


class AuthSettings(BaseSettings):
    """Secret key, the first admin, cookie and login-limit knobs (LEARNINGFLOW_* variables)."""

    model_config = SettingsConfigDict(env_prefix="LEARNINGFLOW_", extra="ignore")

    secret_key: SecretStr = SecretStr("")
    admin_username: str = Field(default="admin", min_length=1, max_length=64)
    admin_password: SecretStr = SecretStr("")
    cookie_secure: bool | None = None  # None: Secure exactly when the request came over HTTPS
    session_hours: float = Field(default=12.0, gt=0)
    login_failures: int = Field(default=5, ge=1)  # per client and username within login_window_s
    login_failures_per_account: int = Field(default=20, ge=1)  # per username from any clients, same window
    login_window_s: float = Field(default=300.0, gt=0)
    # Addresses of reverse proxies whose X-Forwarded-For / -Proto headers are believed (comma-separated, as
    # uvicorn's --forwarded-allow-ips); empty: no proxy, the headers are ignored and a login's client is the
    # connection's own address (uvicorn would otherwise trust them from 127.0.0.1).
    trusted_proxies: str = Field(default="", max_length=2000)


@lru_cache
def get_auth_settings() -> AuthSettings:
    return AuthSettings()


def _key_file() -> Path:
    return get_settings().data_dir / "secret_key"


def secret_key() -> bytes:
    """LEARNINGFLOW_SECRET_KEY, else a random key kept in `<data dir>/secret_key` (mode 0600)."""
    configured = get_auth_settings().secret_key.get_secret_value()
    if configured:
        return configured.encode()
    path = _key_file()
    if not path.exists():
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
        with os.fdopen(fd, "w") as fh:
            fh.write(secrets.token_urlsafe(48))
        try:
            os.link(tmp, path)  # first writer wins; a concurrent process reads the winner's key
        except FileExistsError:
            pass
        finally:
            tmp.unlink()
    return path.read_text().strip().encode()
