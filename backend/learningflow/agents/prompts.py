"""Render the agents' prompt templates from `prompts/`: missing and unknown context both fail loudly.

`render` compares the context with the variables the template (with its includes) reads: a
missing one or one it never reads (a typo, a stale key) is an error naming it; StrictUndefined
backs this up for anything reached at render time (e.g. a missing attribute).
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import jinja2
from jinja2 import meta

from learningflow.settings import get_settings


class PromptContextError(ValueError):
    """A template's context lacks a variable it reads, or holds one it does not read."""


@lru_cache
def _environment(root: str) -> jinja2.Environment:
    return jinja2.Environment(
        loader=jinja2.FileSystemLoader(root),
        undefined=jinja2.StrictUndefined,
        keep_trailing_newline=True,
        trim_blocks=True,
        lstrip_blocks=True,
    )


@lru_cache
def template_variables(name: str, root: str) -> frozenset[str]:
    """Every free variable `name` and the templates it includes read."""
    env = _environment(root)
    seen: set[str] = set()
    found: set[str] = set()
    todo = [name]
    while todo:
        current = todo.pop()
        if current in seen:
            continue
        seen.add(current)
        source = env.loader.get_source(env, current)[0]
        ast = env.parse(source)
        found |= meta.find_undeclared_variables(ast)
        todo.extend(t for t in meta.find_referenced_templates(ast) if t)
    return frozenset(found)


def render(name: str, root: Path | None = None, **context) -> str:
    """Render `prompts/<name>` with exactly the context it reads (no more, no less)."""
    root_s = str(root or get_settings().prompts_dir)
    used = template_variables(name, root_s)
    missing = sorted(used - set(context))
    if missing:
        raise PromptContextError(f"template {name} needs {', '.join(missing)}; add it to the context")
    unknown = sorted(set(context) - used)
    if unknown:
        raise PromptContextError(f"template {name} does not use {', '.join(unknown)}; remove it from the context")
    return _environment(root_s).get_template(name).render(**context)


def select(name: str, context: dict, root: Path | None = None) -> dict:
    """The part of a shared context that template `name` reads (the rest stays out of its prompt)."""
    used = template_variables(name, str(root or get_settings().prompts_dir))
    return {k: v for k, v in context.items() if k in used}
