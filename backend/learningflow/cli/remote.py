"""`learningflow remote`: drive a running LearningFlow server over HTTP with an API token (runs, review, reports).

Every error names what to fix; the token is only ever sent in the Authorization header, never printed.
"""

from __future__ import annotations

from enum import StrEnum
from pathlib import Path
from typing import Annotated, NoReturn

import httpx
import typer
from rich.markup import escape
from rich.table import Table
from rich.text import Text

from learningflow.cli import consoles
from learningflow.sim.outcomes import OUTCOMES

DEFAULT_URL = "http://127.0.0.1:8000"
TIMEOUT_S = 30.0
HOW_TO_TOKEN = (
    "create one on the server's /account page, with POST /api/auth/tokens while signed in, or with "
    "`learningflow users token USERNAME` on the server host; then set LEARNINGFLOW_TOKEN or pass --token"
)

app = typer.Typer(
    help="Talk to a running LearningFlow server with an API token: list, start and control runs, review "
    "proposals, download reports. Set LEARNINGFLOW_URL and LEARNINGFLOW_TOKEN (or pass --url / --token).",
    no_args_is_help=True,
)
out = consoles.console()
err = consoles.console(stderr=True)


class RemoteError(Exception):
    """A request failed; the message says what went wrong and what to do."""


class Action(StrEnum):
    pause = "pause"
    resume = "resume"
    stop = "stop"


class Format(StrEnum):
    html = "html"
    md = "md"
    json = "json"
    pdf = "pdf"


def _detail(response: httpx.Response) -> str:
    """The server's `detail` as one line (FastAPI validation lists become 'field: message; ...')."""
    try:
        detail = response.json().get("detail", "")
    except (ValueError, AttributeError):
        return response.text.strip()[:300] or response.reason_phrase
    if isinstance(detail, list):
        parts = []
        for item in detail:
            loc = [str(p) for p in item.get("loc", []) if p not in ("body", "query", "path")]
            msg = str(item.get("msg", "")).removeprefix("Value error, ")
            parts.append(f"{'.'.join(loc)}: {msg}" if loc else msg)
        return "; ".join(parts)
    return str(detail)


class Remote:
    """An httpx client for one server and token, turning every failure into a RemoteError with a fix."""

    def __init__(self, url: str, token: str | None):
        if not token:
            raise RemoteError(f"no API token: {HOW_TO_TOKEN}")
        self.url = url.rstrip("/")
        self.http = httpx.Client(base_url=self.url, timeout=TIMEOUT_S, headers={"Authorization": f"Bearer {token}"})

    def request(self, method: str, path: str, doing: str, **kwargs) -> httpx.Response:
        """Send one request; `doing` ("approve proposals") completes the message of a 403."""
        try:
            response = self.http.request(method, path, **kwargs)
        except httpx.ConnectError:
            raise RemoteError(
                f"no LearningFlow server answers at {self.url}: start one (`learningflow run`) or fix "
                "--url / LEARNINGFLOW_URL"
            ) from None
        except httpx.TimeoutException:
            raise RemoteError(f"the server at {self.url} did not answer within {TIMEOUT_S:.0f} s; try again") from None
        except (httpx.UnsupportedProtocol, httpx.InvalidURL):
            raise RemoteError(f"{self.url!r} is not a usable URL; give one like {DEFAULT_URL}") from None
        except httpx.HTTPError as exc:
            raise RemoteError(f"talking to {self.url} failed: {exc}") from None
        if response.status_code == 401 or (response.is_redirect and "/login" in response.headers.get("location", "")):
            raise RemoteError(f"token rejected (revoked or mistyped): {HOW_TO_TOKEN}")
        if response.status_code == 403:
            raise RemoteError(f"your role {self._role()} may not {doing}: {_detail(response)}")
        if response.is_error:
            kind = "the server failed" if response.is_server_error else "the server refused"
            raise RemoteError(f"{kind} ({response.status_code}): {_detail(response)}")
        return response

    def json(self, method: str, path: str, doing: str, **kwargs):
        response = self.request(method, path, doing, **kwargs)
        try:
            return response.json()
        except ValueError:
            raise RemoteError(
                f"{self.url} answered {path} with something other than JSON; is --url a LearningFlow server?"
            ) from None

    def _role(self) -> str:
        try:
            response = self.http.get("/api/auth/me")
            return response.json()["role"] if response.status_code == 200 else "(unknown)"
        except (httpx.HTTPError, ValueError, KeyError):
            return "(unknown)"


def _fail(message: str) -> NoReturn:
    err.print(f"[red]error:[/red] {escape(message)}", highlight=False, soft_wrap=True)
    raise typer.Exit(1)


def _remote(ctx: typer.Context) -> Remote:
    url, token = ctx.obj
    try:
        return Remote(url, token)
    except RemoteError as exc:
        _fail(str(exc))


def _call(ctx: typer.Context, method: str, path: str, doing: str, **kwargs):
    """One JSON request for a command, exiting with the error message on failure."""
    try:
        return _remote(ctx).json(method, path, doing, **kwargs)
    except RemoteError as exc:
        _fail(str(exc))


@app.callback()
def connect(
    ctx: typer.Context,
    url: Annotated[str, typer.Option(envvar="LEARNINGFLOW_URL", help="Base URL of the server.")] = DEFAULT_URL,
    token: Annotated[
        str | None,
        typer.Option(
            envvar="LEARNINGFLOW_TOKEN",
            show_default=False,
            help="API token (POST /api/auth/tokens or `learningflow users token`).",
        ),
    ] = None,
) -> None:
    """Connection settings shared by every remote command."""
    ctx.obj = (url, token)


@app.command()
def whoami(ctx: typer.Context) -> None:
    """Show which account and role the token signs in as."""
    me = _call(ctx, "GET", "/api/auth/me", "read the account")
    out.print(f"{me['username']} ({me['role']}) via {me['via']} at {ctx.obj[0]}", markup=False, highlight=False)


def _cells(*values) -> list[Text]:
    """Table cells as plain text: a server value such as "[bold]" is shown, never read as rich markup."""
    return [Text(str(v)) for v in values]


@app.command()
def runs(ctx: typer.Context) -> None:
    """List the runs on the server, newest first."""
    rows = _call(ctx, "GET", "/api/runs", "list runs")
    if not rows:
        out.print("no runs yet; start one with `learningflow remote start`")
        return
    table = Table("id", "name", "method", "state", "episodes")
    for r in rows:
        done = f"{r['episodes_done']}/{r['total_episodes']}"
        table.add_row(*_cells(r["id"], r["name"], r["method"], r["state"], done))
    out.print(table)


def _scto(evaluation: dict) -> Table:
    """The S/C/TO percentages per evaluated cell of one stored evaluation."""
    table = Table("scenario", "density", "S %", "C %", "TO %", title=f"S/C/TO ({evaluation['episodes_per_cell']}/cell)")
    for c in evaluation["cells"]:
        n = c.get("episodes") or 0
        pct = [f"{100 * c.get(o, 0) / n:.1f}" if n else "-" for o in OUTCOMES]
        table.add_row(*_cells(c["scenario"], c["density"], *pct))
    return table


@app.command()
def show(ctx: typer.Context, run: Annotated[int, typer.Argument(help="Run id.")]) -> None:
    """Show a run: state, stage, its latest proposal and, if it was evaluated, the last S/C/TO matrix."""
    remote = _remote(ctx)
    try:
        r = remote.json("GET", f"/api/runs/{run}", "read runs")
        evaluations = remote.json("GET", f"/api/runs/{run}/evaluations", "read evaluations")
    except RemoteError as exc:
        _fail(str(exc))
    p = r["latest_proposal"]
    lines = [
        f"run {r['id']} {r['name']!r}: {r['state']}"
        + (f" (control requested: {r['control']})" if r["control"] else ""),
        f"method {r['method']}, algorithm {r['algorithm']}, scenario {r['scenario']}, approval {r['approval_mode']}",
        f"stage {r['stages_done']}/{r['total_stages']}, episodes {r['episodes_done']}/{r['total_episodes']}"
        + (f", cell {r['active_cell']}" if r["active_cell"] else ""),
        f"latest proposal {p['id']}: {p['status']} (stage {p['stage_index']})" if p else "no proposal yet",
    ]
    if r["error"]:
        lines.append(f"error: {r['error']}")
    out.print("\n".join(lines), markup=False, highlight=False)
    if evaluations:
        out.print(_scto(evaluations[-1]))
    else:
        out.print("no S/C/TO evaluation yet", markup=False, highlight=False)


@app.command()
def start(
    ctx: typer.Context,
    name: Annotated[str | None, typer.Option(help="Run name.")] = None,
    method: Annotated[str | None, typer.Option(help="Method preset, e.g. learningflow or vanilla.")] = None,
    algorithm: Annotated[str | None, typer.Option(help="RL algorithm, e.g. ppo.")] = None,
    scenario: Annotated[str | None, typer.Option(help="Scenario, e.g. merging.")] = None,
    total_episodes: Annotated[int | None, typer.Option(help="Episode budget of the run.")] = None,
    stage_episodes: Annotated[int | None, typer.Option(help="Episodes per stage (N_C; 100 by default).")] = None,
    approval_mode: Annotated[str | None, typer.Option(help="manual, auto_curriculum or auto.")] = None,
    reward_interval: Annotated[
        int | None, typer.Option(help="Episodes between reward revisions (N_R; 1000 by default).")
    ] = None,
    eps_start: Annotated[float | None, typer.Option(help="eps of the curriculum at stage 0.")] = None,
    eps_decay: Annotated[float | None, typer.Option(help="eps is multiplied by this every stage.")] = None,
    eps_floor: Annotated[float | None, typer.Option(help="eps never goes below this.")] = None,
) -> None:
    """Start a run (POST /api/runs) and print its id; options left out take the server's defaults."""
    eps = {"start": eps_start, "decay": eps_decay, "floor": eps_floor}
    given = {
        "reward_interval": reward_interval,
        "eps_schedule": {k: v for k, v in eps.items() if v is not None} or None,
        "name": name,
        "method": method,
        "algorithm": algorithm,
        "scenario": scenario,
        "total_episodes": total_episodes,
        "stage_episodes": stage_episodes,
        "approval_mode": approval_mode,
    }
    r = _call(ctx, "POST", "/api/runs", "start runs", json={k: v for k, v in given.items() if v is not None})
    typer.echo(r["id"])
    err.print(f"started run {r['id']} {r['name']!r} ({r['state']})", markup=False, highlight=False)


@app.command()
def control(
    ctx: typer.Context,
    run: Annotated[int, typer.Argument(help="Run id.")],
    action: Annotated[Action, typer.Argument(help="pause, resume or stop.")],
) -> None:
    """Pause, resume or stop a run (a training run acts on it at the next stage boundary)."""
    r = _call(ctx, "POST", f"/api/runs/{run}/control", "control runs", json={"action": action.value})
    pending_note = f" (requested: {r['control']})" if r["control"] else ""
    out.print(f"run {run}: {r['state']}{pending_note}", markup=False, highlight=False)


@app.command()
def report(
    ctx: typer.Context,
    run: Annotated[int, typer.Argument(help="Run id.")],
    format: Annotated[Format, typer.Option("--format", help="html, md, json or pdf.")] = Format.html,
    output: Annotated[
        Path | None, typer.Option(help="File to write (default: learningflow-run-RUN.FORMAT here).")
    ] = None,
) -> None:
    """Download a run's report and write it to a file."""
    _download(ctx, f"/runs/{run}/report.{format.value}", output or Path(f"learningflow-run-{run}.{format.value}"))


def _download(ctx: typer.Context, path: str, target: Path) -> None:
    """GET `path` and write the body to `target` (its folder must exist)."""
    if not target.parent.is_dir():
        _fail(f"directory {target.parent} does not exist; create it or choose another --output")
    try:
        response = _remote(ctx).request("GET", path, "read reports")
    except RemoteError as exc:
        _fail(str(exc))
    target.write_bytes(response.content)
    out.print(f"wrote {target} ({len(response.content)} bytes)", markup=False, highlight=False)
