"""The CLI's rich consoles: on a terminal its width; piped to a file or another program, wide enough that
tables are never cut to 80 columns ("Me...", "Hi..."); and a progress bar that a log file can show too."""

from __future__ import annotations

import sys
import time

from rich.console import Console
from rich.progress import Progress, TaskID

PIPED_WIDTH = 240  # columns of a table written to a file or a pipe
LOG_EVERY_S = 60.0  # seconds between two progress lines on a console that is no terminal


def console(stderr: bool = False, **options) -> Console:
    stream = sys.stderr if stderr else sys.stdout
    width = None if stream.isatty() else PIPED_WIDTH
    return Console(stderr=stderr, width=width, **options)


class LoggedProgress(Progress):
    """rich's Progress; on a console that is no terminal (a log file, a pipe, `nohup`), which never shows a live
    bar, it prints the bar's line at the first update and then at most every `every_s` seconds."""

    def __init__(self, *columns, every_s: float = LOG_EVERY_S, **options):
        super().__init__(*columns, **options)
        self.every_s = every_s
        self._printed_at: float | None = None

    def update(self, task_id: TaskID, **changes) -> None:
        super().update(task_id, **changes)
        if self.console.is_terminal:
            return
        now = time.monotonic()
        if self._printed_at is None or now - self._printed_at >= self.every_s:
            self._printed_at = now
            self.console.print(self.make_tasks_table(self.tasks))
