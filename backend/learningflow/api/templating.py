"""Jinja2 templates from `frontend/templates`, with a safe markdown filter for agent analyses."""

from __future__ import annotations

from fastapi.templating import Jinja2Templates
from markdown_it import MarkdownIt
from markupsafe import Markup

from learningflow.api.auth import template_context
from learningflow.settings import get_settings

_markdown = MarkdownIt("commonmark", {"html": False})  # raw HTML in agent output is escaped

templates = Jinja2Templates(
    directory=str(get_settings().frontend_dir / "templates"), context_processors=[template_context]
)
templates.env.filters["markdown"] = lambda text: Markup(_markdown.render(text or ""))
