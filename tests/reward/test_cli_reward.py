"""`learningflow reward check`: verdict, reasons, ranges and exit codes, on recorded states."""

from __future__ import annotations

import json
from pathlib import Path

from learningflow.cli.reward import EXIT_REJECTED, app
from learningflow.sim.scenarios import default_reward_code
from typer.testing import CliRunner

runner = CliRunner()
HOSTILE = Path(__file__).parent / "hostile"
ARGS = ["--scenario", "merging", "--n-states", "40"]


def test_default_reward_is_accepted_with_ranges(tmp_path: Path) -> None:
    path = tmp_path / "merging.py"
    path.write_text(default_reward_code("merging"))
    result = runner.invoke(app, ["check", str(path), *ARGS])
    assert result.exit_code == 0, result.output
    assert "ACCEPTED" in result.output
    assert "component ranges" in result.output
    for name in ("progress", "speed", "success", "collision"):
        assert name in result.output


def test_hostile_program_is_rejected_with_its_reason() -> None:
    result = runner.invoke(app, ["check", str(HOSTILE / "subclasses_escape.py"), *ARGS])
    assert result.exit_code == EXIT_REJECTED
    assert "REJECTED" in result.output
    assert "starting with '_'" in result.output


def test_runtime_failure_is_rejected_with_the_state(tmp_path: Path) -> None:
    result = runner.invoke(app, ["check", str(HOSTILE / "nan_output.py"), *ARGS])
    assert result.exit_code == EXIT_REJECTED
    assert "NaN" in result.output and "state #0" in result.output


def test_json_report(tmp_path: Path) -> None:
    path = tmp_path / "loiter.py"
    path.write_text(
        "def reward(state):\n"
        "    speed = 1.0 * state.speed / state.speed_limit\n"
        "    success = 10.0 if state.success else 0.0\n"
        "    return speed + success, {'speed': speed, 'success': success}\n"
    )
    result = runner.invoke(app, ["check", str(path), *ARGS, "--json"])
    assert result.exit_code == 0, result.output
    report = json.loads(result.output.strip().splitlines()[-1])
    assert report["ok"] is True
    assert any("paper's failure case" in w for w in report["warnings"])
    assert set(report["component_ranges"]) == {"speed", "success"}


def test_unknown_scenario_is_a_usage_error(tmp_path: Path) -> None:
    path = tmp_path / "r.py"
    path.write_text(default_reward_code("merging"))
    result = runner.invoke(app, ["check", str(path), "--scenario", "nowhere"])
    assert result.exit_code == 2
    assert "valid scenarios" in result.output


def test_a_binary_file_blames_the_file_and_a_static_refusal_needs_no_recording(tmp_path: Path) -> None:
    binary = tmp_path / "reward.py"
    binary.write_bytes(bytes(range(128, 256)))
    result = runner.invoke(app, ["check", str(binary), *ARGS])
    said = " ".join(result.output.replace("│", " ").split())
    assert result.exit_code == 2 and "is not UTF-8 text" in said and "Invalid value for FILE" in said
    assert "--scenario" not in said
    broken = tmp_path / "broken.py"
    broken.write_text("def reward(state):\n    return (\n")
    result = runner.invoke(app, ["check", str(broken), *ARGS, "--json"])
    report = json.loads(result.output.strip().splitlines()[-1])
    assert result.exit_code == EXIT_REJECTED and report["n_states"] == 0  # refused before any state was recorded
    assert "syntax error" in report["errors"][0] and report["seconds"] >= 0
    moon = runner.invoke(app, ["check", str(broken), "--scenario", "moon"])
    assert moon.exit_code == 2 and "valid scenarios: merging, overtaking" in " ".join(
        moon.output.replace("│", " ").split()
    )
