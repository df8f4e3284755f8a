"""Render the agents' prompt templates from `prompts/` (StrictUndefined: missing context fails loudly)."""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import jinja2

from learningflow.settings import get_settings


@lru_cache
def _environment(root: str) -> jinja2.Environment:
    return jinja2.Environment(
        loader=jinja2.FileSystemLoader(root),
        undefined=jinja2.StrictUndefined,
        keep_trailing_newline=True,
        trim_blocks=True,
        lstrip_blocks=True,
    )


def render(name: str, root: Path | None = None, **context) -> str:
    """Render `prompts/<name>` with exactly the given context."""
    env = _environment(str(root or get_settings().prompts_dir))
    return env.get_template(name).render(**context)
