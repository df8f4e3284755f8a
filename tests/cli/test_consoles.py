"""CLI tables written to a pipe or a file keep their full width (never cut to 80 columns)."""

from __future__ import annotations

import io

from learningflow.cli.consoles import PIPED_WIDTH, console
from rich.table import Table


def test_a_piped_console_is_wide_and_a_table_keeps_its_words(monkeypatch):
    piped = io.StringIO()  # not a terminal
    monkeypatch.setattr("sys.stdout", piped)
    out = console()
    assert out.width == PIPED_WIDTH
    table = Table(*[f"{d} density S / C / TO %" for d in ("empty", "low", "medium", "high")])
    table.add_row("Merging 100 / 0 / 0", "Medium 94 / 6 / 0", "High 74 / 20 / 6", "Highest 56 / 40 / 4")
    out.print(table)
    text = piped.getvalue()
    assert "Medium 94 / 6 / 0" in text and "Highest 56 / 40 / 4" in text and "…" not in text
