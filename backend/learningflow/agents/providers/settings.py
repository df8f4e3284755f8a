"""LLM connection settings (`LEARNINGFLOW_LLM_*`): they name the key variable, never hold a key."""

from __future__ import annotations

import os
import re
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

ENV_PREFIX = "LEARNINGFLOW_LLM_"
_ENV_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


class ModelPrice(BaseModel):
    """USD per 1000 tokens for one model."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    prompt_per_1k: float = Field(ge=0)
    completion_per_1k: float = Field(ge=0)


class LLMSettings(BaseSettings):
    """Where and how to call an OpenAI-compatible chat endpoint (OpenAI, vLLM, Ollama, llama.cpp).

    Set from the environment (`LEARNINGFLOW_LLM_MODEL=...`, `LEARNINGFLOW_LLM_PRICES='{...}'`)
    or keyword arguments. Unknown keys and unknown `LEARNINGFLOW_LLM_*` variables are errors.
    """

    model_config = SettingsConfigDict(env_prefix=ENV_PREFIX, extra="forbid", hide_input_in_errors=True, frozen=True)

    base_url: str = "https://api.openai.com/v1"
    model: str = "gpt-4o-mini"
    # NAME of the environment variable holding the key, read at call time; None = send no key
    # (local servers such as Ollama or llama.cpp ignore it).
    api_key_env: str | None = "OPENAI_API_KEY"
    temperature: float = Field(default=0.2, ge=0.0, le=2.0)
    max_tokens: int | None = Field(default=None, gt=0)
    timeout_s: float = Field(default=60.0, gt=0)  # per HTTP attempt
    max_retries: int = Field(default=4, ge=0)  # extra attempts after the first
    backoff_initial_s: float = Field(default=1.0, ge=0)
    backoff_max_s: float = Field(default=30.0, ge=0)
    prices: dict[str, ModelPrice] = Field(default_factory=dict)  # model -> USD per 1k tokens
    replay_transcript: Path | None = None  # JSON transcript for the "replay" provider

    @field_validator("base_url")
    @classmethod
    def _http_url(cls, value: str) -> str:
        if not value.startswith(("http://", "https://")):
            raise ValueError("base_url must start with http:// or https://")
        return value.rstrip("/")

    @field_validator("api_key_env")
    @classmethod
    def _env_var_name(cls, value: str | None) -> str | None:
        if value is not None and not _ENV_NAME.match(value):
            # The value is not echoed: a key pasted here by mistake must not reach a log.
            raise ValueError(
                "api_key_env must be the NAME of an environment variable (e.g. OPENAI_API_KEY), not the key itself"
            )
        return value

    @model_validator(mode="before")
    @classmethod
    def _no_unknown_env(cls, data: Any) -> Any:
        known = {ENV_PREFIX + name.upper() for name in cls.model_fields}
        unknown = sorted(k for k in os.environ if k.upper().startswith(ENV_PREFIX) and k.upper() not in known)
        if unknown:
            raise ValueError(f"unknown environment variable(s) {', '.join(unknown)}; known: {', '.join(sorted(known))}")
        return data

    @model_validator(mode="after")
    def _backoff_order(self) -> LLMSettings:
        if self.backoff_max_s < self.backoff_initial_s:
            raise ValueError("backoff_max_s must be >= backoff_initial_s")
        return self
