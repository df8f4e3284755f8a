"""`learningflow`: run the studio, the web server or a worker, migrate, benchmark."""

from __future__ import annotations

import typer

from learningflow.cli import (
    bench,
    embedded,
    evaluate,
    experiment,
    remote,
    remote_experiment,
    remote_review,  # noqa: F401 (registers pending, approve, reject, replan on `remote`)
    reward,
    train,
    users,
)
from learningflow.rl.schedule import DEMO_REWARD_INTERVAL, DEMO_STAGE_EPISODES, DEMO_TOTAL_EPISODES

app = typer.Typer(help="LearningFlow Studio: human-in-the-loop training of driving policies.", no_args_is_help=True)
app.add_typer(bench.app, name="bench")
app.command(name="train")(train.train)
app.command(name="eval")(evaluate.evaluate)
app.add_typer(users.app, name="users")
app.add_typer(reward.app, name="reward")
remote.app.add_typer(remote_experiment.app, name="experiment")
app.add_typer(remote.app, name="remote")
app.add_typer(experiment.app, name="experiment")


@app.command()
def run(
    host: str = typer.Option("127.0.0.1", help="Address the web server binds (loopback by default)."),
    port: int = typer.Option(8000, help="Port of the web server."),
    demo: bool = typer.Option(True, help="Create a demo run on start."),
    demo_episodes: int = typer.Option(DEMO_TOTAL_EPISODES, help="Episode budget of the demo run."),
    stage_episodes: int = typer.Option(
        DEMO_STAGE_EPISODES, help="Episodes per stage of the demo run (short, so it shows results in minutes)."
    ),
    reward_interval: int = typer.Option(
        DEMO_REWARD_INTERVAL, help="Episodes between reward revisions of the demo run (the paper's N_R is 1000)."
    ),
) -> None:
    """Start everything on this machine (SQLite, a local Celery worker, the web server)."""
    embedded.run_embedded(host, port, demo, demo_episodes, stage_episodes, reward_interval)


@app.command()
def migrate() -> None:
    """Apply the database migrations (DATABASE_URL, or the embedded SQLite file)."""
    embedded.migrate()
    typer.echo("database is up to date")


@app.command()
def serve(
    host: str = typer.Option("127.0.0.1", help="Address to bind."),
    port: int = typer.Option(8000, help="Port to bind."),
) -> None:
    """Run only the web server (a worker must run elsewhere)."""
    import os

    from learningflow.auth.bootstrap import ensure_first_admin
    from learningflow.settings import get_settings

    ensure_first_admin(typer.echo, require_configured=bool(get_settings().database_url))

    os.execvp(embedded.server_command(host, port)[0], embedded.server_command(host, port))


@app.command()
def worker(concurrency: int = typer.Option(2, help="Worker threads (stages run in parallel up to this).")) -> None:
    """Run only a Celery worker on the configured broker."""
    import os

    cmd = embedded.worker_command(concurrency)
    os.execvp(cmd[0], cmd)


if __name__ == "__main__":
    app()
