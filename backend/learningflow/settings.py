"""Process-wide settings from the environment (pydantic-settings); embedded defaults need no services."""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from functools import lru_cache
from pathlib import Path

from pydantic import AliasChoices, Field
from pydantic_settings import BaseSettings, SettingsConfigDict

REPO_ROOT = Path(__file__).resolve().parents[2]


class Settings(BaseSettings):
    """Where data lives, which database and broker to use, and how the web server binds."""

    model_config = SettingsConfigDict(env_prefix="LEARNINGFLOW_", extra="forbid")

    data_dir: Path = REPO_ROOT / ".var"
    database_url: str = Field(default="", validation_alias=AliasChoices("DATABASE_URL", "LEARNINGFLOW_DATABASE_URL"))
    redis_url: str = Field(default="", validation_alias=AliasChoices("REDIS_URL", "LEARNINGFLOW_REDIS_URL"))
    host: str = "127.0.0.1"
    port: int = 8000
    frontend_dir: Path = REPO_ROOT / "frontend"
    prompts_dir: Path = REPO_ROOT / "prompts"
    sse_poll_s: float = 0.5  # s, fallback poll of the event table when no Redis wakes us up
    experiment_max_runs: int = Field(200, ge=1)  # runs one experiment may hold (scenarios x methods x ... x seeds)

    def resolved_database_url(self) -> str:
        return self.database_url or f"sqlite:///{self.data_dir / 'learningflow.db'}"

    @property
    def checkpoints_dir(self) -> Path:
        return self.data_dir / "checkpoints"

    @property
    def broker_dir(self) -> Path:
        return self.data_dir / "broker"


@lru_cache
def get_settings() -> Settings:
    return Settings()


@contextmanager
def scoped_environ(values: Mapping[str, str | None], on_change: Callable[[], None] = lambda: None) -> Iterator[None]:
    """Set (None: unset) these environment variables for the block, then restore the caller's values.

    `on_change` runs after each switch, e.g. to clear the caches that read the environment.
    """
    saved = {k: os.environ.get(k) for k in values}
    _set_environ(values)
    on_change()
    try:
        yield
    finally:
        _set_environ(saved)
        on_change()


def _set_environ(values: Mapping[str, str | None]) -> None:
    for k, v in values.items():
        if v is None:
            os.environ.pop(k, None)
        else:
            os.environ[k] = v
