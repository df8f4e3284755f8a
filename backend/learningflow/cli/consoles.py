"""The CLI's rich consoles: on a terminal its width; piped to a file or another program, wide enough that
tables are never cut to 80 columns ("Me...", "Hi...")."""

from __future__ import annotations

import sys

from rich.console import Console

PIPED_WIDTH = 240  # columns of a table written to a file or a pipe


def console(stderr: bool = False, **options) -> Console:
    stream = sys.stderr if stderr else sys.stdout
    width = None if stream.isatty() else PIPED_WIDTH
    return Console(stderr=stderr, width=width, **options)
