"""CLI tables written to a pipe or a file keep their full width (never cut to 80 columns); progress reaches a log."""

from __future__ import annotations

import io

from learningflow.cli.consoles import PIPED_WIDTH, LoggedProgress, console
from rich.console import Console
from rich.progress import MofNCompleteColumn, TextColumn
from rich.table import Table
from rich.text import Text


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


def _progress_lines(every_s: float, terminal: bool) -> list[str]:
    log = io.StringIO()
    out = Console(file=log, force_terminal=terminal, width=120)
    columns = (TextColumn("run 7"), MofNCompleteColumn())
    with LoggedProgress(*columns, console=out, every_s=every_s, auto_refresh=False) as bar:
        task = bar.add_task("", total=10)
        for done in (3, 6):
            bar.update(task, completed=done)
    lines = [" ".join(Text.from_ansi(line).plain.split()) for line in log.getvalue().splitlines()]
    return [line for line in lines if "run 7" in line]


def test_progress_written_to_a_log_prints_lines_a_live_bar_would_show():
    assert _progress_lines(every_s=0.0, terminal=False) == ["run 7 3/10", "run 7 6/10", "run 7 6/10"]  # + the end
    assert _progress_lines(every_s=3600.0, terminal=False) == ["run 7 3/10", "run 7 6/10"]  # the first, the end
    assert _progress_lines(every_s=0.0, terminal=True) == ["run 7 0/10", "run 7 6/10"]  # the live bar, drawn in place


def test_following_an_experiment_in_a_log_says_what_it_counts():
    from learningflow.cli.experiment_view import follow_experiment

    def detail(status: str, episodes: list[int], evaluated: int) -> dict:
        runs = [{"episodes_done": n, "evaluated": i < evaluated} for i, n in enumerate(episodes)]
        finished = sum(n == 200 for n in episodes)
        experiment = {"id": 3, "status": status, "runs": 2, "finished": finished, "evaluated": evaluated}
        experiment["spec"] = {"total_episodes": 200}
        return {"experiment": experiment, "runs": runs}

    reads = iter([detail("running", [100, 50], 0), detail("done", [200, 200], 2)])
    log = io.StringIO()
    last = follow_experiment(lambda: next(reads), poll_s=0.0, console=Console(file=log, width=200))
    assert last["experiment"]["status"] == "done"
    lines = [" ".join(line.split()) for line in log.getvalue().splitlines() if "experiment 3" in line]
    assert "150/402 episodes and evaluations; runs 0/2 finished, 0 evaluated" in lines[0]  # 2 x (200 + 1)
    assert "402/402 episodes and evaluations; runs 2/2 finished, 2 evaluated" in lines[-1]
