"""`check_reward`: static checks here, then a dry run in a limited child process, then magnitudes.

This is the one gate every reward program passes, whether a model or a person wrote it.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import learningflow
from learningflow.reward.errors import RewardCodeError, SandboxEnvironmentError
from learningflow.reward.magnitude import SLOW_CALL_US, analyse
from learningflow.reward.pool import WarmPool, pool_for
from learningflow.reward.program import code_hash, compile_reward, explain_field_types
from learningflow.reward.states import loiter_probes, recorded_states, terminal_probes
from learningflow.sim.reward_state import RewardState

_PACKAGE_ROOT = Path(learningflow.__file__).resolve().parents[1]
MAX_CALL_US = 20_000.0  # a reward slower than this per step would dominate training time


@dataclass(frozen=True)
class DryRunLimits:
    """Resource limits of the dry-run child process."""

    cpu_seconds: float = 5.0  # RLIMIT_CPU, on top of interpreter start-up
    memory_mb: int = 256  # RLIMIT_AS, on top of what the interpreter maps at start-up
    wall_seconds: float = 20.0  # killed after this, whatever it is doing


@dataclass
class RewardCheckReport:
    """Verdict of `check_reward`: errors reject, warnings inform the reviewer.

    `component_ranges` maps each component to (min, mean, max) over the states and the probes.
    """

    ok: bool
    errors: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    component_ranges: dict[str, tuple[float, float, float]] = field(default_factory=dict)
    scenario: str = ""
    code_hash: str = ""
    n_states: int = 0  # recorded (or given) states evaluated
    n_probes: int = 0  # probe states (terminal outcomes, no progress) evaluated on top
    call_us: float | None = None  # median sandboxed call time in the dry run

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON types: ranges become [min, mean, max] lists."""
        data = asdict(self)
        data["component_ranges"] = {k: list(v) for k, v in self.component_ranges.items()}
        return data

    def to_json(self) -> str:
        return json.dumps(self.to_dict())


def check_reward(
    code: str,
    scenario: str,
    states: Sequence[RewardState] | None = None,
    *,
    limits: DryRunLimits | None = None,
) -> RewardCheckReport:
    """Validate, dry-run and size up `code`; SandboxEnvironmentError if the sandbox itself fails."""
    limits = limits or DryRunLimits()
    report = RewardCheckReport(ok=False, scenario=scenario, code_hash=code_hash(code))
    try:
        compile_reward(code)
    except RewardCodeError as exc:
        report.errors.append(str(exc))
        return report

    given = list(recorded_states(scenario) if states is None else states)
    if not given or not all(type(s) is RewardState for s in given):
        raise SandboxEnvironmentError("check_reward needs a non-empty list of RewardState")
    for s in given:
        explain_field_types(s)  # a simulator bug must not look like a reward-code failure
    probes = terminal_probes(given) + loiter_probes(given)
    evaluated = given + probes
    report.n_states, report.n_probes = len(given), len(probes)

    answer = _dry_run(code, evaluated, limits)
    if not answer["ok"]:
        report.errors.append(_describe_failure(answer, evaluated, len(given)))
        return report

    results = [(float(t), dict(c)) for t, c in answer["results"]]
    magnitudes = analyse(evaluated, results)
    report.component_ranges = magnitudes.component_ranges
    report.warnings.extend(magnitudes.warnings)
    report.call_us = float(answer["call_us"])
    if report.call_us > MAX_CALL_US:
        report.errors.append(
            f"reward code takes {report.call_us / 1000:.1f} ms per call (limit "
            f"{MAX_CALL_US / 1000:.0f} ms); it runs every environment step, simplify it"
        )
    elif report.call_us > SLOW_CALL_US:
        report.warnings.append(f"reward code takes {report.call_us:.0f} us per call; it runs every environment step")
    report.ok = not report.errors
    return report


def _describe_failure(answer: dict[str, Any], states: Sequence[RewardState], n_given: int) -> str:
    message = answer["error"]
    if answer.get("lineno") is not None:
        message = f"line {answer['lineno']}: {message}"
    index = answer.get("state_index")
    if index is None:
        return message
    s = states[index]
    outcome = next((o for o in ("success", "collided", "timeout") if getattr(s, o)), "running")
    kind = f"state #{index}" if index < n_given else f"probe state #{index - n_given}"
    return f"{message} (on {kind}: step {s.step} of {s.max_steps}, {outcome})"


def _child_env() -> dict[str, str]:
    """A minimal environment: no API keys or settings leak into the child."""
    return {
        "PATH": os.environ.get("PATH", "/usr/bin:/bin"),
        "PYTHONPATH": str(_PACKAGE_ROOT),
        "PYTHONDONTWRITEBYTECODE": "1",
        "PYTHONHASHSEED": "0",
        "OPENBLAS_NUM_THREADS": "1",
        "OMP_NUM_THREADS": "1",
        "MKL_NUM_THREADS": "1",
        "LANG": "C.UTF-8",
    }


def dry_run_pool() -> WarmPool:
    """The warm children of this process (the web server and the workers fill it when they start)."""
    return pool_for([sys.executable, "-s", "-m", "learningflow.reward.dryrun"], _child_env, str(_PACKAGE_ROOT))


def _dry_run(code: str, states: Sequence[RewardState], limits: DryRunLimits) -> dict[str, Any]:
    request = {
        "code": code,
        "states": [s.as_dict() for s in states],
        "cpu_seconds": limits.cpu_seconds,
        "memory_mb": limits.memory_mb,
    }
    timed_out = False
    try:
        proc = dry_run_pool().take()  # started ahead: past the interpreter start and imports, one use only
    except OSError as exc:
        raise SandboxEnvironmentError(f"could not start the dry-run process: {exc}") from exc
    try:
        stdout, stderr = proc.communicate(json.dumps(request), timeout=limits.wall_seconds)
        rc = proc.returncode
    except subprocess.TimeoutExpired:
        timed_out = True
        proc.kill()
        stdout, stderr = proc.communicate()
        rc = None

    lines = [ln for ln in stdout.splitlines() if ln.startswith("{")]
    ready = bool(lines) and lines[0] == '{"ready": true}'
    if not ready:
        raise SandboxEnvironmentError(f"the dry-run process did not start (exit {rc}): {stderr.strip()[-800:]}")
    if len(lines) >= 2:
        return json.loads(lines[-1])
    if rc is not None and rc > 0 and "MemoryError" not in stderr:
        raise SandboxEnvironmentError(f"the dry-run process failed (exit {rc}): {stderr[-800:]}")
    return {"ok": False, "phase": "run", "error": _death_reason(rc, timed_out, stderr, limits)}


def _death_reason(rc: int | None, timed_out: bool, stderr: str, limits: DryRunLimits) -> str:
    if timed_out:
        return (
            f"reward code exceeded the wall-clock limit of {limits.wall_seconds:g} s "
            "(an endless or very long computation); keep it to a few arithmetic operations"
        )
    if rc in (-signal.SIGXCPU, -signal.SIGKILL):
        return (
            f"reward code exceeded the CPU-time limit of {limits.cpu_seconds:g} s "
            "(an endless or very long computation); keep it to a few arithmetic operations"
        )
    if "MemoryError" in stderr:
        return (
            f"reward code ran out of memory (limit {limits.memory_mb} MB); do not build large lists, strings or arrays"
        )
    if rc is not None and rc < 0:
        name = signal.Signals(-rc).name
        return f"reward code crashed the dry-run process ({name}); simplify the data it builds"
    return f"reward code ended the dry-run process (exit {rc}): {stderr.strip()[-400:]}"
