"""`learningflow train`: one whole run headless (auto-approved), with a progress bar and a summary.

The run goes through the same run state machine as in the dashboard and is stored in the same database,
so it can be opened in the UI afterwards; the follow-up work runs in this process.
"""

from __future__ import annotations

import threading
import time
from collections import Counter, deque

import typer
from rich.progress import BarColumn, MofNCompleteColumn, TextColumn, TimeElapsedColumn, TimeRemainingColumn

from learningflow.cli import consoles
from learningflow.rl.presets import METHODS
from learningflow.rl.schedule import REWARD_INTERVAL, SEED_STRIDE, STAGE_EPISODES, TOTAL_EPISODES
from learningflow.rl.settings import ALGORITHMS, EpsSchedule
from learningflow.sim.outcomes import OUTCOMES
from learningflow.sim.scenarios import SCENARIOS

_EPS = EpsSchedule()  # the CLI shows the run defaults


class LocalDispatcher:
    """The runs Dispatcher in this process: follow-up tasks run one after another, in order."""

    def __init__(self) -> None:
        self.tasks: deque[tuple] = deque()

    def plan(self, run_id: int, delay_s: float = 0.0) -> None:
        time.sleep(delay_s)  # a failed round's backoff: this process has nothing else to do meanwhile
        self.tasks.append(("plan", run_id))

    def train(self, run_id: int, stage_index: int) -> None:
        self.tasks.append(("train", run_id, stage_index))

    def drain(self) -> None:
        from learningflow import runs

        while self.tasks:
            kind, *args = self.tasks.popleft()
            if kind == "plan":
                runs.plan(*args, self)
            else:
                runs.run_stage(*args, self)


def outcome_rates(outcomes: list[str]) -> dict[str, float]:
    n = max(len(outcomes), 1)
    counts = Counter(outcomes)
    return {o: 100.0 * counts[o] / n for o in OUTCOMES}


def _sct(rates: dict[str, float]) -> str:
    return f"S {rates['success']:.0f}% C {rates['collision']:.0f}% TO {rates['timeout']:.0f}%"


def _outcomes(run_id: int, window: int | None = None) -> list[str]:
    from sqlmodel import col, select

    from learningflow.store.db import session_scope
    from learningflow.store.models import Episode

    with session_scope() as session:
        query = select(Episode.outcome).where(Episode.run_id == run_id).order_by(col(Episode.index).desc())
        return list(session.exec(query.limit(window) if window else query).all())


def train(
    scenario: str = typer.Option("merging", help=f"Scenario: {', '.join(SCENARIOS)}."),
    method: str = typer.Option(
        "learningflow",
        help="Method preset: vanilla (manual reward, target task mix, no agents), learningflow, "
        "learningflow_no_analysis, autoreward_iter0 / autoreward_iter5 (reward revised only between whole trainings).",
    ),
    algorithm: str = typer.Option("ppo", help=f"Learner: {', '.join(ALGORITHMS)} (DQN on Discrete(75), SAC relaxed)."),
    episodes: int = typer.Option(TOTAL_EPISODES, "--episodes", "-n", min=1, help="Total training episodes of the run."),
    stage_episodes: int | None = typer.Option(
        None,
        min=1,
        show_default=False,
        help=f"Episodes per stage (the paper re-plans the curriculum every N_C={STAGE_EPISODES} episodes); "
        f"default {STAGE_EPISODES}, or the whole budget when it is smaller.",
    ),
    reward_interval: int = typer.Option(
        REWARD_INTERVAL, min=1, help="Episodes between reward revisions (the paper's N_R=1000)."
    ),
    eps_start: float = typer.Option(_EPS.start, min=0, max=1, help="eps of the curriculum at stage 0."),
    eps_decay: float = typer.Option(_EPS.decay, min=0, max=1, help="eps is multiplied by this every stage."),
    eps_floor: float = typer.Option(_EPS.floor, min=0, max=1, help="eps never goes below this."),
    seed: int = typer.Option(0, min=0, help=f"Run seed (stage i trains with seed + {SEED_STRIDE} i)."),
    team: str = typer.Option("offline", help="Agent team: offline (rule-based, no LLM), openai, replay."),
    name: str = typer.Option("", help="Run name shown in the dashboard."),
    window: int = typer.Option(100, min=1, help="Episodes in the S/C/TO window of the progress bar."),
    select_last: int = typer.Option(
        1,
        min=1,
        max=20,
        help="Final policy: the best of the last K checkpoints on validation seeds (disjoint from the evaluation "
        "seeds), as the experiments do; 1 takes the latest.",
    ),
    validation_episodes: int = typer.Option(
        10, min=1, help="Validation episodes per density for --select-last (motion mode random)."
    ),
) -> None:
    """Train one run headless (every proposal auto-approved) and print a summary; the run is stored as in the UI."""
    from pydantic import ValidationError

    from learningflow import runs
    from learningflow.cli.embedded import migrate
    from learningflow.schemas import RunCreate
    from learningflow.store.db import session_scope
    from learningflow.store.models import Run

    if stage_episodes is not None and stage_episodes > episodes:  # the API refuses it too
        raise typer.BadParameter(
            f"{stage_episodes} is longer than the whole budget (--episodes {episodes}); give at most {episodes}",
            param_hint="--stage-episodes",
        )
    if method not in METHODS:
        raise typer.BadParameter(f"unknown method {method!r}; valid: {', '.join(METHODS)}", param_hint="--method")
    try:
        data = RunCreate(
            name=name or f"{scenario} {method} {algorithm} (cli)",
            scenario=scenario,
            method=method,
            algorithm=algorithm,
            total_episodes=episodes,
            stage_episodes=stage_episodes or min(STAGE_EPISODES, episodes),
            reward_interval=reward_interval,
            eps_schedule={"start": eps_start, "decay": eps_decay, "floor": eps_floor},
            approval_mode="auto",
            agent_team=team,
            seed=seed,
            selection={"last": select_last, "episodes": validation_episodes},
        )
    except ValidationError as exc:
        msgs = "; ".join(f"{'.'.join(map(str, e['loc'])) or 'run'}: {e['msg']}" for e in exc.errors())
        typer.echo(f"error: {msgs}", err=True)
        raise typer.Exit(2) from None
    migrate()
    dispatcher = LocalDispatcher()
    run_id = runs.create_run(data, dispatcher).id
    failure: list[BaseException] = []

    def work() -> None:
        try:
            dispatcher.drain()
        except BaseException as exc:  # reported below; the run row holds the state and error
            failure.append(exc)

    console = consoles.console()
    started = time.monotonic()
    worker = threading.Thread(target=work, name=f"run{run_id}", daemon=True)
    worker.start()
    columns = (
        TextColumn("[bold]run {task.fields[run]}[/] {task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("episodes  last {task.fields[window]}: {task.fields[sct]}"),
        TimeElapsedColumn(),
        TextColumn("ETA"),
        TimeRemainingColumn(),
    )
    with consoles.LoggedProgress(*columns, console=console, transient=False) as progress:
        task = progress.add_task(f"{scenario}/{method}/{algorithm}", total=episodes, run=run_id, window=window, sct="-")
        while worker.is_alive():
            worker.join(0.5)
            recent = _outcomes(run_id, window)
            with session_scope() as session:
                done = session.get(Run, run_id).episodes_done
            progress.update(
                task,
                completed=max(done, len(recent)) if recent else done,
                sct=_sct(outcome_rates(recent)) if recent else "-",
            )
    from learningflow import evaluations

    if select_last > 1 and not failure:
        console.print(f"validating the last {select_last} checkpoints to choose the final policy ...")
        evaluations.validate_here(run_id)
    final = evaluations.final_checkpoint(run_id)
    with session_scope() as session:
        run = session.get(Run, run_id)
        summary = {
            "state": run.state,
            "episodes": run.episodes_done,
            "stages": run.stages_done,
            "timesteps": run.timesteps_done,
            "error": run.error,
            "checkpoint": final[0] if final else "",
            "chosen": final[1] if final else {},
        }
    everything, recent = _outcomes(run_id), _outcomes(run_id, window)
    console.print(
        f"run {run_id} {summary['state']}: {summary['episodes']} episodes in {summary['stages']} stages, "
        f"{summary['timesteps']} timesteps, {time.monotonic() - started:.0f} s"
    )
    console.print(f"  all episodes:    {_sct(outcome_rates(everything))}")
    console.print(f"  last {len(recent):>4}:       {_sct(outcome_rates(recent))}")
    if summary["checkpoint"]:
        console.print(f"  final checkpoint: {summary['checkpoint']}  (evaluate: learningflow eval --run-id {run_id})")
        chosen = summary["chosen"]
        if chosen.get("candidates"):
            scores = ", ".join(f"stage {c['stage_index']} {c['success']:.0f}%" for c in chosen["candidates"])
            console.print(f"  chosen by {chosen['rule']} (validation success: {scores})")
    if failure or summary["state"] != "done":
        reason = summary["error"] or (f"{type(failure[0]).__name__}: {failure[0]}" if failure else "not finished")
        console.print(f"[red]run {run_id} ended {summary['state']}: {reason}[/]")
        raise typer.Exit(1)
