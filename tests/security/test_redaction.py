"""The settings page never shows a secret: one redaction rule set, proven on settings with every secret set."""

from __future__ import annotations

from urllib.parse import quote

import pytest
from learningflow.agents.providers.settings import LLMSettings
from learningflow.api.routes.admin_pages import load_llm_settings, settings_sections
from learningflow.api.templating import templates
from learningflow.auth.service import Principal
from learningflow.auth.settings import AuthSettings
from learningflow.leases import LeaseSettings
from learningflow.redact import MASK, UNSET, is_secret_name, redact, redact_url
from learningflow.settings import Settings
from pydantic import BaseModel, SecretStr

SECRETS = {
    "db": "db-pass/XYZ@1",  # characters that URL quoting changes: the quoted form must not leak either
    "redis": "redis-pass-XYZ2",
    "secret_key": "secret-key-XYZ3",
    "admin_password": "admin-pass-XYZ4",
    "llm_key": "sk-llm-key-XYZ5",
}


@pytest.fixture
def all_secrets_set(monkeypatch, tmp_path):
    monkeypatch.setenv("MY_LLM_KEY", SECRETS["llm_key"])
    server = Settings(
        data_dir=tmp_path,
        DATABASE_URL=f"postgresql+psycopg://lfuser:{quote(SECRETS['db'], safe='')}@db.internal:5432/lf",
        REDIS_URL=f"redis://:{SECRETS['redis']}@redis.internal:6379/0",
    )
    auth = AuthSettings(secret_key=SECRETS["secret_key"], admin_password=SECRETS["admin_password"])
    llm = LLMSettings(api_key_env="MY_LLM_KEY", base_url="http://llm.internal:8080/v1")
    return server, auth, llm, LeaseSettings()


def _secret_fields_are_all_set(model: BaseModel) -> None:
    """Guards this test: a secret field added later must be given a value above, or the test says so."""
    for name in type(model).model_fields:
        value = getattr(model, name)
        if isinstance(value, SecretStr) or is_secret_name(name):
            plain = value.get_secret_value() if isinstance(value, SecretStr) else value
            assert plain, f"{type(model).__name__}.{name} is a secret: set it in all_secrets_set"


def test_no_secret_reaches_the_rendered_settings_page(all_secrets_set):
    server, auth, llm, leases = all_secrets_set
    for model in (server, auth, llm, leases):
        _secret_fields_are_all_set(model)
    sections = settings_sections(server, auth, llm, leases)
    admin = Principal(user_id=1, username="root", role="admin", via="session")
    page = templates.get_template("admin.html").render(
        users=[], roles=["viewer", "reviewer", "admin"], me=1, sections=sections, current_user=admin, csrf_token=""
    )
    for secret in SECRETS.values():
        for form in {secret, quote(secret, safe=""), quote(secret)}:
            assert form not in page, f"{form!r} is on the settings page"
    # what is not secret stays visible, so an admin can still read the configuration
    assert "postgresql+psycopg://lfuser:***@db.internal:5432/lf" in page
    assert "redis://:***@redis.internal:6379/0" in page
    assert "http://llm.internal:8080/v1" in page and "gpt-4o-mini" in page
    values = {s["title"]: s["rows"] for s in sections}
    assert values["Accounts and sessions"]["secret_key"] == MASK
    assert values["Accounts and sessions"]["admin_username"] == "admin"
    assert values["LLM connection"]["api_key"] == MASK and values["LLM connection"]["max_tokens"] is None
    assert values["Stage leases"]["stage_lease_s"] == 60.0


def test_unset_secrets_say_so_and_the_llm_key_is_read_from_its_variable(monkeypatch, tmp_path):
    monkeypatch.delenv("MY_LLM_KEY", raising=False)
    sections = settings_sections(
        Settings(data_dir=tmp_path, DATABASE_URL="", REDIS_URL=""),
        AuthSettings(secret_key="", admin_password=""),
        LLMSettings(api_key_env="MY_LLM_KEY"),
        LeaseSettings(),
    )
    values = {s["title"]: s["rows"] for s in sections}
    assert values["Accounts and sessions"]["admin_password"] == UNSET
    assert values["LLM connection"]["api_key"] == UNSET
    assert values["LLM connection"]["api_key_env"] == "MY_LLM_KEY"  # the variable's name, so the admin knows it
    assert values["Server"]["database (effective)"] == f"sqlite:///{tmp_path / 'learningflow.db'}"


def test_secret_names_are_whole_words():
    for name in (
        "secret_key",
        "admin_password",
        "api_token",
        "apiKey",
        "OPENAI_API_KEY",
        "db-passwd",
        "credentials",
        "Authorization",
        "proxy_authorization",
    ):
        assert is_secret_name(name), name
    for name in ("max_tokens", "keyboard_layout", "monkey", "database_url", "session_hours", "passage", "api_key_env"):
        assert not is_secret_name(name), name


def test_redact_walks_models_mappings_and_urls():
    class Inner(BaseModel):
        token: str = "tok-1"
        url: str = "https://bob:pw-2@example.org/x?api_key=k-3&page=2"
        note: str = "plain"

    class Outer(BaseModel):
        inner: Inner = Inner()
        extra: dict = {"nested": {"password": "pw-4"}, "list": ["redis://:pw-5@h/0"], "credentials": {"a": "b"}}
        password_hash: SecretStr = SecretStr("pw-6")

    out = redact(Outer())
    text = repr(out)
    for secret in ("tok-1", "pw-2", "k-3", "pw-4", "pw-5", "pw-6", "'b'"):
        assert secret not in text, secret
    assert out["inner"]["url"] == "https://bob:***@example.org/x?api_key=***&page=2"
    assert out["inner"]["note"] == "plain" and out["extra"]["credentials"] == MASK


def test_urls_without_secrets_are_unchanged():
    for url in ("sqlite:////var/lib/lf/learningflow.db", "redis://localhost:6379/0", "https://example.org/?page=2"):
        assert redact_url(url) == url
    assert redact_url("postgresql://user@host/db") == "postgresql://user@host/db"  # no password to hide


def test_llm_settings_that_do_not_parse_show_why_without_their_value(monkeypatch):
    monkeypatch.setenv("LEARNINGFLOW_LLM_PRICES", "{not json sk-secret-123")
    llm, error = load_llm_settings()
    assert llm is None and "prices" in error and "sk-secret-123" not in error
