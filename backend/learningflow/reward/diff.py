"""Unified diff of two reward programs, as the review panel, the audit trail and the agents' memory show it."""

from __future__ import annotations

import difflib


def unified_diff(old: str, new: str, old_name: str = "active", new_name: str = "proposed") -> str:
    return "".join(difflib.unified_diff(old.splitlines(True), new.splitlines(True), old_name, new_name))
