"""check_reward: dry run in a limited child process, the report, and whose fault a failure is."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from learningflow.reward import (
    DryRunLimits,
    RewardCheckReport,
    SandboxEnvironmentError,
    check_reward,
)
from learningflow.reward import check as check_module
from learningflow.sim.reward_state import RewardState
from learningflow.sim.scenarios import default_reward_code

HOSTILE = Path(__file__).parent / "hostile"


def test_default_reward_passes_with_ranges(states: list[RewardState]) -> None:
    report = check_reward(default_reward_code("merging"), "merging", states)
    assert report.ok, report.errors
    assert report.n_states == len(states) and report.n_probes > 0
    assert report.call_us is not None and report.call_us > 0
    for lo, mean, hi in report.component_ranges.values():
        assert lo <= mean <= hi
    assert report.component_ranges["success"][2] == 10.0  # probes reach the terminal reward


def test_report_is_json_serializable(states: list[RewardState]) -> None:
    report = check_reward(default_reward_code("merging"), "merging", states)
    data = json.loads(report.to_json())
    assert data["ok"] is True
    assert data["component_ranges"]["collision"][0] == -10.0
    assert data == report.to_dict()


def test_static_error_is_reported_without_a_dry_run(states: list[RewardState]) -> None:
    report = check_reward("def reward(state):\n    return open('x'), {}\n", "merging", states)
    assert isinstance(report, RewardCheckReport)
    assert not report.ok and report.n_states == 0
    assert report.errors[0].startswith("line 2:")


def test_runtime_error_names_line_and_state(states: list[RewardState]) -> None:
    code = "def reward(state):\n    x = 1.0\n    y = x / (state.step - state.step)\n    return y, {'y': y}\n"
    report = check_reward(code, "merging", states)
    assert not report.ok
    assert "line 3: reward code raised ZeroDivisionError" in report.errors[0]
    assert "state #0" in report.errors[0]


def test_terminal_only_failure_is_found_by_a_probe(states: list[RewardState]) -> None:
    code = (
        "def reward(state):\n    bonus = float('nan') if state.timeout else 0.0\n    return bonus, {'bonus': bonus}\n"
    )
    clean = [s for s in states if not s.timeout]
    report = check_reward(code, "merging", clean)
    assert not report.ok
    assert "NaN" in report.errors[0] and "probe state" in report.errors[0]


def test_warnings_do_not_reject(states: list[RewardState]) -> None:
    code = (
        "def reward(state):\n"
        "    speed = 1.0 * state.speed / state.speed_limit\n"
        "    success = 10.0 if state.success else 0.0\n"
        "    return speed + success, {'speed': speed, 'success': success}\n"
    )
    report = check_reward(code, "merging", states)
    assert report.ok
    assert any("paper's failure case" in w for w in report.warnings)
    assert any("component 'speed' alone pays" in w for w in report.warnings)


def test_cpu_limit_rejects_with_reason(states: list[RewardState]) -> None:
    code = (HOSTILE / "cpu_burn.py").read_text()
    report = check_reward(code, "merging", states, limits=DryRunLimits(cpu_seconds=1.0, wall_seconds=30.0))
    assert not report.ok
    assert "CPU-time limit of 1 s" in report.errors[0]


def test_wall_clock_limit_rejects_with_reason(states: list[RewardState]) -> None:
    code = (HOSTILE / "cpu_burn.py").read_text()
    report = check_reward(code, "merging", states, limits=DryRunLimits(cpu_seconds=60.0, wall_seconds=1.0))
    assert not report.ok
    assert "wall-clock limit of 1 s" in report.errors[0]


def test_sandbox_that_cannot_start_is_an_environment_error(
    states: list[RewardState], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(check_module.sys, "executable", "/nonexistent/python")
    with pytest.raises(SandboxEnvironmentError, match="could not start"):
        check_reward(default_reward_code("merging"), "merging", states)


def test_child_that_cannot_import_is_an_environment_error(
    states: list[RewardState], monkeypatch: pytest.MonkeyPatch
) -> None:
    # An interpreter that exits at once stands for a child whose imports fail (works installed or not).
    monkeypatch.setattr(check_module.sys, "executable", "/bin/false")
    with pytest.raises(SandboxEnvironmentError, match="did not start"):
        check_reward(default_reward_code("merging"), "merging", states)


def test_child_environment_carries_no_secrets(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("OPENAI_API_KEY", "sk-secret")
    monkeypatch.setenv("DATABASE_URL", "postgresql://user:pw@host/db")
    env = check_module._child_env()
    assert "sk-secret" not in json.dumps(env) and "pw@host" not in json.dumps(env)


def test_state_list_must_hold_reward_states() -> None:
    with pytest.raises(SandboxEnvironmentError, match="RewardState"):
        check_reward(default_reward_code("merging"), "merging", [{"speed": 1.0}])  # type: ignore[list-item]


def test_unknown_scenario_lists_the_valid_ones() -> None:
    with pytest.raises(ValueError, match="valid scenarios: merging"):
        check_reward(default_reward_code("merging"), "nowhere")


@pytest.mark.slow
def test_recorded_states_are_used_by_default() -> None:
    report = check_reward(default_reward_code("merging"), "merging")
    assert report.ok, report.errors
    assert report.n_states == 200


def test_states_with_numpy_values_are_an_environment_error(states: list[RewardState]) -> None:
    import dataclasses

    import numpy as np

    bad = [dataclasses.replace(states[0], progress=np.float64(1.0)), *states[1:]]
    with pytest.raises(SandboxEnvironmentError, match="RewardState.progress"):
        check_reward(default_reward_code("merging"), "merging", bad)


def test_slow_reward_is_rejected_by_its_time_per_call(states: list[RewardState]) -> None:
    code = (
        "def reward(state):\n"
        "    row = [0.5] * 4000\n"
        "    n = 0.0\n"
        "    for i in range(1500):\n"
        "        n = n + row.count(0.25)\n"
        "    return 1.0, {'a': 1.0}\n"
    )
    report = check_reward(code, "merging", states[:1], limits=DryRunLimits(cpu_seconds=10.0, wall_seconds=60.0))
    assert not report.ok
    assert "ms per call (limit 20 ms)" in report.errors[0]
