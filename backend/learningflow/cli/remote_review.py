"""`learningflow remote pending|approve|reject|replan`: review proposals over HTTP, steering included (another
cell, this stage's eps, structured feedback), and act on a failed round (re-plan, own reward, active reward)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from learningflow.cli.remote import Remote, RemoteError, _call, _cells, _fail, _remote, app, out


def _component_option(flag: str, what: str):
    return Annotated[
        list[str] | None,
        typer.Option(flag, show_default=False, help=f"Feedback: {what} this reward component (repeatable)."),
    ]


Raise = _component_option("--raise", "raise")
Lower = _component_option("--lower", "lower")
Keep = _component_option("--keep", "keep the weight of")
NextCell = Annotated[
    str | None, typer.Option(help="Feedback: the next stage's cell (density/motion) or easier / harder / same.")
]


def _feedback(next_cell: str | None, raise_: list[str] | None, lower: list[str] | None, keep: list[str] | None):
    """The structured feedback of the options, or None when none was given."""
    components = {name: d for d, names in (("raise", raise_), ("lower", lower), ("keep", keep)) for name in names or []}
    feedback = {k: v for k, v in (("next_cell", next_cell), ("components", components)) if v}
    return feedback or None


def _open(remote: Remote, run_id: int | None) -> list[tuple[dict, dict]]:
    """(run, proposal) pairs a reviewer can act on now: pending for the stage the run waits at, or a failed round."""
    if run_id is None:
        candidates = [
            r for r in remote.json("GET", "/api/runs", "list runs") if r["state"] in ("awaiting_review", "paused")
        ]
    else:
        candidates = [remote.json("GET", f"/api/runs/{run_id}", "read runs")]
    found = []
    for r in candidates:
        for p in remote.json("GET", f"/api/runs/{r['id']}/proposals", "read proposals"):
            if p["actionable"] or p["recoverable"]:
                found.append((r, p))
    return found


@app.command()
def pending(
    ctx: typer.Context,
    run: Annotated[int | None, typer.Option("--run", help="Only this run (default: every run).")] = None,
) -> None:
    """List the proposals awaiting review and the failed rounds waiting for a person (act on them by id)."""
    try:
        found = _open(_remote(ctx), run)
    except RemoteError as exc:
        _fail(str(exc))
    if not found:
        out.print("no proposal awaits review" + (f" in run {run}" if run is not None else ""))
        return
    table = Table("proposal", "run", "name", "stage", "cell", "team", "status")
    for r, p in found:
        status = "pending" if p["actionable"] else "failed: replan, or approve with --reward-file / --keep-reward"
        cells = (p["id"], r["id"], r["name"], p["stage_index"], p["curriculum_cell"] or "-", p["team_label"], status)
        table.add_row(*_cells(*cells))
    out.print(table)


@app.command()
def approve(
    ctx: typer.Context,
    proposal: Annotated[int, typer.Argument(help="Proposal id (see `remote pending`).")],
    comment: Annotated[str, typer.Option(help="Optional note for the audit trail and the agents.")] = "",
    reward_file: Annotated[
        Path | None, typer.Option(help="Train on this reward program instead (checked and dry-run on the server).")
    ] = None,
    keep_reward: Annotated[bool, typer.Option("--keep-reward", help="Train on the active reward instead.")] = False,
    cell: Annotated[str | None, typer.Option(help="Train this cell (density/motion) instead of the proposed.")] = None,
    eps: Annotated[
        float | None, typer.Option(min=0.0, max=1.0, help="This stage's eps (default: the schedule's).")
    ] = None,
    next_cell: NextCell = None,
    raise_: Raise = None,
    lower: Lower = None,
    keep: Keep = None,
) -> None:
    """Approve a proposal, as it is or with your changes; the run trains its next stage."""
    body: dict = {"comment": comment, "keep_active_reward": keep_reward}
    if reward_file is not None:
        try:
            body["reward_code"] = reward_file.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            _fail(f"--reward-file {reward_file}: cannot read it as UTF-8 text ({exc})")
    body |= {k: v for k, v in (("curriculum_cell", cell), ("eps", eps)) if v is not None}
    if feedback := _feedback(next_cell, raise_, lower, keep):
        body["feedback"] = feedback
    result = _call(ctx, "POST", f"/api/proposals/{proposal}/approve", "approve proposals", json=body)
    out.print(f"approved proposal {proposal}; stage {result['stage_index']} trains next", markup=False, highlight=False)


@app.command()
def reject(
    ctx: typer.Context,
    proposal: Annotated[int, typer.Argument(help="Proposal id (see `remote pending`).")],
    comment: Annotated[str, typer.Option(help="What the agents should change (or give structured feedback).")] = "",
    next_cell: NextCell = None,
    raise_: Raise = None,
    lower: Lower = None,
    keep: Keep = None,
) -> None:
    """Reject a proposal with a comment and/or structured feedback; the agents propose again with it."""
    feedback = _feedback(next_cell, raise_, lower, keep)
    if not comment.strip() and feedback is None:
        raise typer.BadParameter(
            "say what the agents should change: --comment, or feedback (--next-cell, --raise, --lower, --keep)",
            param_hint="--comment",
        )
    body = {"comment": comment} | ({"feedback": feedback} if feedback else {})
    _call(ctx, "POST", f"/api/proposals/{proposal}/reject", "reject proposals", json=body)
    out.print(f"rejected proposal {proposal}", markup=False, highlight=False)


@app.command()
def replan(
    ctx: typer.Context,
    proposal: Annotated[int, typer.Argument(help="The failed round's proposal id (see `remote pending`).")],
    team: Annotated[
        str | None, typer.Option(help="Re-plan with this agent team: offline (no LLM), openai, replay.")
    ] = None,
    comment: Annotated[str, typer.Option(help="Optional note for the audit trail.")] = "",
) -> None:
    """Plan a failed round again, by the run's agent team or another one."""
    body = {"comment": comment} | ({"agent_team": team} if team else {})
    _call(ctx, "POST", f"/api/proposals/{proposal}/replan", "re-plan proposals", json=body)
    out.print(
        f"re-planning proposal {proposal}'s round" + (f" with team {team}" if team else ""),
        markup=False,
        highlight=False,
    )
