"""Experiments on the real stack (uvicorn, a Celery worker on the filesystem broker, SQLite): a tiny grid
trained and evaluated over two worker processes, its stream, its reports, its controls, and bad bodies."""

from __future__ import annotations

import json
import subprocess

import httpx
import pytest
from learningflow.cli.embedded import worker_command
from learningflow.cli.local_processes import stop_processes
from learningflow.cli.main import app
from learningflow.schemas.experiment_requests import EXPERIMENT_SELECT_LAST
from typer.testing import CliRunner

from tests.support.stack import REPO

TINY = {
    "name": "tiny",
    "scenarios": ["merging"],
    "methods": ["vanilla", "learningflow"],
    "seeds": [0, 1],
    "total_episodes": 4,
    "stage_episodes": 2,
    "reward_interval": 2,
    "eval_episodes": 2,
    # the experiments' rule, on 2 validation episodes a density (default 10)
    "selection": {"last": EXPERIMENT_SELECT_LAST, "episodes": 2},
    "rank_episodes": 2,  # the K-candidate short evaluation, 2 episodes a candidate (default 10)
}


@pytest.fixture
def second_worker(sqlite_stack):
    """One more worker process on the stack's broker and database: the grid goes over two."""
    log = sqlite_stack.logs / "worker2.log"
    proc = subprocess.Popen(
        worker_command(1), env=sqlite_stack.env, cwd=REPO, stdout=open(log, "w"), stderr=subprocess.STDOUT
    )
    yield log
    stop_processes([proc], timeout_s=3)


def stream_events(stack, path: str, read_s: float = 5.0) -> list[dict]:
    """The SSE events of `path` until the server ends the stream (or `read_s` passes without a byte)."""
    events, current = [], {}
    try:
        with httpx.stream(
            "GET", stack.base_url + path, headers=stack.auth_headers, timeout=httpx.Timeout(10, read=read_s)
        ) as response:
            for line in response.iter_lines():
                if line.startswith(("id:", "event:", "data:")):
                    key, _, value = line.partition(":")
                    current[key] = json.loads(value) if key == "data" else value.strip()
                elif line == "" and current:
                    events.append(current)
                    current = {}
    except httpx.ReadTimeout:
        pass
    return events


def test_tiny_experiment_trains_evaluates_and_fills_the_table(sqlite_stack, second_worker):
    stack = sqlite_stack
    created = stack.http.post("/api/experiments", json=TINY)
    assert created.status_code == 201, created.text
    experiment = created.json()
    assert experiment["runs"] == 4 and experiment["status"] == "running"
    assert experiment["spec"]["algorithms"] == ["ppo"]  # the default filled in and stored
    eid = experiment["id"]

    detail = stack.wait_for(
        lambda: (d := stack.http.get(f"/api/experiments/{eid}").json())["experiment"]["status"] == "done" and d,
        timeout=600,
        interval=2,
        what="the tiny experiment to finish",
    )
    assert all(r["state"] == "done" and r["evaluated"] for r in detail["runs"])
    table = detail["table"]
    assert [(r["method"], r["n"], r["seeds"]) for r in table["rows"]] == [
        ("vanilla", 2, [0, 1]),
        ("learningflow", 2, [0, 1]),
    ]
    for row in table["rows"]:
        for density in ("empty", "low", "medium", "high"):
            cell = row["cells"][density]
            assert sum(cell[o]["mean"] for o in ("success", "collision", "timeout")) == pytest.approx(100.0)
    (diff,) = table["differences"]
    assert diff["n"] == 2 and all(isinstance(c["success"]["verdict"], str) for c in diff["cells"].values())
    assert table["excluded"] == [] and table["waiting"] == 0
    # each final checkpoint was evaluated on its own scenario, on the experiment's seeds, 2 episodes per cell
    for run in detail["runs"]:
        (evaluation,) = stack.http.get(f"/api/runs/{run['id']}/evaluations").json()
        assert {c["scenario"] for c in evaluation["cells"]} == {"merging"}
        assert evaluation["episodes_per_cell"] == 2 and evaluation["budget"] == 4
        # the experiments' rule: the better of the two checkpoints on the validation seeds (a chord of its own)
        chosen = evaluation["selection"]
        assert [c["stage_index"] for c in chosen["candidates"]] == [0, 1] and chosen["chosen_stage"] in (0, 1)
        assert evaluation["checkpoint"].endswith(f"stage{chosen['chosen_stage']}.zip")
        page = stack.http.get(f"/runs/{run['id']}")  # an ordinary run page, linked back to its experiment
        assert page.status_code == 200 and f'href="/experiments/{eid}"' in page.text
    assert detail["eval_seeds"][0] == {
        "scenario": "merging",
        "density": "empty",
        "first": 3_000_000_000,
        "last": 3_000_000_001,
    }
    (lf_curricula, _) = detail["curricula"]
    assert lf_curricula["stages"] and all(s["proposal_id"] for s in lf_curricula["stages"])
    assert [(c["method"], c["episodes"], c["seeds"]) for c in detail["curves"]] == [
        ("vanilla", [4], [2]),  # one short block per run, both seeds
        ("learningflow", [4], [2]),
    ]
    assert "learningflow.train" in second_worker.read_text()  # the second worker took runs too

    events = stream_events(stack, f"/api/experiments/{eid}/events")
    assert events[0]["event"] == "runs" and len(events[0]["data"]["runs"]) == 4  # a snapshot first
    assert events[-1]["event"] == "end" and events[-1]["data"] == {"status": "done"}
    assert stream_events(stack, f"/api/experiments/{eid}/events?after={events[0]['id']}")[0]["event"] == "end"

    md = stack.http.get(f"/experiments/{eid}/report.md")
    assert md.status_code == 200 and "## Table I" in md.text and "| Merging | LearningFlow | PPO | 2 |" in md.text
    assert "| 4 | Merging | LearningFlow | PPO | 2 |" in md.text  # the budget table (its one budget, the total)
    (stack_used,) = detail["environments"]  # both workers run this venv on this machine: one numeric stack
    assert stack_used["runs"] == sorted(r["id"] for r in detail["runs"]) and "numpy " in stack_used["label"]
    assert f"| Trained with | {stack_used['label']} (every checkpoint) |" in md.text
    html = stack.http.get(f"/experiments/{eid}/report.html").text
    assert "Plotly" in html and 'id="table-one"' in html and "<script src=" not in html  # self-contained
    pdf = stack.http.get(f"/experiments/{eid}/report.pdf", timeout=120)
    assert pdf.status_code == 200 and pdf.content.startswith(b"%PDF")
    exported = stack.http.get(f"/experiments/{eid}/report.json").json()
    assert exported == stack.http.get(f"/api/experiments/{eid}").json()  # the response model drops no key
    listed = stack.http.get("/api/experiments").json()
    assert next(e for e in listed if e["id"] == eid)["evaluated"] == 4


@pytest.mark.slow  # trains until every run reached a stage boundary twice
def test_experiment_pauses_resumes_and_stops_as_a_whole(sqlite_stack):
    stack = sqlite_stack
    body = {**TINY, "name": "controls", "total_episodes": 400, "stage_episodes": 2, "methods": ["learningflow"]}
    eid = stack.http.post("/api/experiments", json=body).json()["id"]
    paused = stack.http.post(f"/api/experiments/{eid}/control", json={"action": "pause"})
    assert paused.status_code == 200 and len(paused.json()["applied"]) == 2
    stack.wait_for(
        lambda: stack.http.get(f"/api/experiments/{eid}").json()["experiment"]["status"] == "paused",
        what="every run paused",
    )
    again = stack.http.post(f"/api/experiments/{eid}/control", json={"action": "pause"}).json()
    assert again["applied"] == [] and "already paused" in again["skipped"][0]["reason"]
    resumed = stack.http.post(f"/api/experiments/{eid}/control", json={"action": "resume"}).json()
    assert len(resumed["applied"]) == 2
    stopped = stack.http.post(f"/api/experiments/{eid}/control", json={"action": "stop"}).json()
    assert len(stopped["applied"]) == 2
    detail = stack.wait_for(
        lambda: (d := stack.http.get(f"/api/experiments/{eid}").json())["experiment"]["status"] == "stopped" and d,
        what="every run stopped",
    )
    assert {r["state"] for r in detail["runs"]} == {"stopped"}
    assert [e["reason"] for e in detail["table"]["excluded"]] == ["stopped", "stopped"]  # said, not hidden
    nothing = stack.http.post(f"/api/experiments/{eid}/control", json={"action": "stop"})
    assert nothing.status_code == 409 and "no run still training" in nothing.json()["detail"]


@pytest.mark.parametrize(
    ("change", "field", "words"),
    [
        ({"methods": ["vanilla", "magic"]}, "methods", "valid methods: vanilla, learningflow"),
        ({"algorithms": ["ppo", "ppo"]}, "algorithms", "each at most once"),
        ({"scenarios": ["moon"]}, "scenarios", "valid scenarios: merging, overtaking"),
        ({"seeds": []}, "seeds", "at least 1"),
        ({"seeds": [3, 3]}, "seeds", "repeated: 3"),
        ({"eval_seed": 1}, None, "overlap the training seeds"),
        ({"seeds": list(range(150)), "methods": ["vanilla", "learningflow"]}, None, "over the limit of 200"),
        ({"total_episodes": 1}, None, "below one stage"),
        # one run's training seeds reach the validation seeds: the whole grid is refused, saying which run
        ({"seeds": [0, 9_500], "selection": {"last": 2, "seed": 10_000}}, None, "seed 9500 would be refused"),
        ({"preset": "table9"}, "preset", "table1"),
        ({"seeds": [0], "bogus": 1}, "bogus", "Extra inputs"),
    ],
)
def test_bad_experiments_are_refused_and_nothing_is_created(sqlite_stack, change, field, words):
    stack = sqlite_stack
    before = (len(stack.http.get("/api/experiments").json()), len(stack.http.get("/api/runs").json()))
    response = stack.http.post("/api/experiments", json={**TINY, **change})
    assert response.status_code == 422, response.text
    (error, *_) = response.json()["detail"]
    assert words in error["msg"]
    if field:
        assert error["loc"][-1] == field
    assert (len(stack.http.get("/api/experiments").json()), len(stack.http.get("/api/runs").json())) == before
    assert stack.http.get("/api/experiments/999999").status_code == 404


def test_remote_cli_starts_follows_shows_and_exports_an_experiment(sqlite_stack, tmp_path):
    stack = sqlite_stack
    token = stack.http.post("/api/auth/tokens", json={"name": "experiments"}).raise_for_status().json()["token"]
    env = {"LEARNINGFLOW_URL": stack.base_url, "LEARNINGFLOW_TOKEN": token}
    args = ["--seeds", "5,", "-n", "2", "--stage-episodes", "2", "--scenarios", "merging", "--methods", "vanilla"]
    started = CliRunner().invoke(app, ["remote", "experiment", "start", *args, "--eval-episodes", "1"], env=env)
    assert started.exit_code == 0, started.output
    eid = int(started.stdout.strip().splitlines()[0])
    assert "1 runs" in started.stderr and "Table I" in started.stdout  # followed to the end, then the table
    assert "one seed" not in started.stdout  # no pairs: vanilla alone
    detail = stack.http.get(f"/api/experiments/{eid}").json()
    assert detail["experiment"]["status"] == "done" and detail["runs"][0]["seed"] == 5
    shown = CliRunner().invoke(app, ["remote", "experiment", "show", str(eid)], env=env)
    assert shown.exit_code == 0 and f"experiment {eid}" in shown.stdout and "Vanilla" in shown.stdout
    (stack_used,) = detail["environments"]
    assert f"trained with {stack_used['label']} (every checkpoint)" in " ".join(shown.stdout.split())
    target = tmp_path / "exp.md"
    written = CliRunner().invoke(app, ["remote", "experiment", "report", str(eid), "--output", str(target)], env=env)
    assert written.exit_code == 0 and "## Table I" in target.read_text()
    refused = CliRunner().invoke(app, ["remote", "experiment", "start", "--methods", "magic", "--no-follow"], env=env)
    assert refused.exit_code == 1 and "methods: unknown 'magic'" in refused.stderr


def test_local_cli_refuses_a_bad_grid_before_touching_anything(tmp_path):
    result = CliRunner().invoke(
        app, ["experiment", "start", "--seeds", "1,1", "--detach"], env={"LEARNINGFLOW_DATA_DIR": str(tmp_path)}
    )
    assert result.exit_code == 2 and "seeds must be distinct; repeated: 1" in result.stderr
    assert not any(tmp_path.iterdir())  # no database, no broker folders
    bad_seeds = CliRunner().invoke(app, ["experiment", "start", "--seeds", "a,b"])
    assert bad_seeds.exit_code == 2 and "not a seed count or list" in bad_seeds.output
