"""compile_reward and RewardProgram: good code runs and is checked per call; bad code is refused."""

from __future__ import annotations

import dataclasses
import hashlib
import math

import pytest
from learningflow.reward import (
    RewardCodeError,
    RewardProgram,
    RewardRuntimeError,
    compile_reward,
)
from learningflow.sim.reward_state import RewardState
from learningflow.sim.scenarios import default_reward_code

GOOD = '''
def reward(state: "RewardState") -> tuple[float, dict[str, float]]:
    """Progress, speed tracking and terminal outcomes."""
    components = {}
    components["progress"] = 0.1 * state.progress
    components["speed"] = 0.05 * min(state.speed / state.speed_limit, 1.0)
    components["heading"] = -0.02 * math.fabs(state.heading_error)
    components["headway"] = -0.1 * np.clip(1.0 - state.time_headway, 0.0, 1.0)
    components["terminal"] = 10.0 if state.success else (-10.0 if state.collided else 0.0)
    total = sum(components.values())
    return total, components
'''


def test_good_code_runs_and_returns_plain_floats(state: RewardState) -> None:
    program = compile_reward(GOOD)
    total, components = program(state)
    assert set(components) == {"progress", "speed", "heading", "headway", "terminal"}
    assert all(type(v) is float for v in components.values())
    assert type(total) is float
    assert total == pytest.approx(sum(components.values()))
    assert components["progress"] == pytest.approx(0.1 * state.progress)


def test_code_hash_is_sha256_of_the_text() -> None:
    program = compile_reward(GOOD)
    assert isinstance(program, RewardProgram)
    assert program.code == GOOD
    assert program.code_hash == hashlib.sha256(GOOD.encode()).hexdigest()


def test_compile_is_cached_by_text() -> None:
    assert compile_reward(GOOD) is compile_reward(GOOD)


def test_scenario_default_reward_compiles(states: list[RewardState]) -> None:
    program = compile_reward(default_reward_code("merging"))
    for s in states:
        total, components = program(s)
        assert math.isfinite(total)


def test_loops_comprehensions_and_unpacking_work(state: RewardState) -> None:
    code = """
def reward(state):
    weights = {"speed": 0.1, "progress": 0.2}
    raw = {"speed": state.speed / state.speed_limit, "progress": state.progress}
    components = {name: weights[name] * value for name, value in raw.items()}
    bonus = 0.0
    for i in range(3):
        bonus += 0.01 * i
    a, b = 1.0, 2.0
    components["bonus"] = bonus * a / b
    components["lane"] = [0.0, 0.1, 0.2][state.lane_index]
    total = 0.0
    for v in components.values():
        total += v
    return total, components
"""
    total, components = compile_reward(code)(state)
    assert components["bonus"] == pytest.approx(0.015)
    assert components["lane"] == pytest.approx(0.1)
    assert total == pytest.approx(sum(components.values()))


def test_numpy_results_are_converted_to_float(state: RewardState) -> None:
    code = "def reward(state):\n    x = np.tanh(state.speed)\n    return x, {'x': x}\n"
    total, components = compile_reward(code)(state)
    assert type(total) is float and type(components["x"]) is float


@pytest.mark.parametrize(
    ("code", "fragment"),
    [
        ("import os\ndef reward(state):\n    return 0.0, {'a': 0.0}\n", "imports are not allowed"),
        ("def reward(state):\n    import math\n    return 0.0, {'a': 0.0}\n", "imports"),
        ("def reward(s, t):\n    return 0.0, {'a': 0.0}\n", "exactly one parameter"),
        ("def helper(x):\n    return x\ndef reward(state):\n    return 0.0, {}\n", "exactly one"),
        ("def rewrd(state):\n    return 0.0, {'a': 0.0}\n", "named `reward`"),
        ("W = 1.0\ndef reward(state):\n    return W, {'a': W}\n", "inside reward()"),
        ("def reward(state):\n    return state.sped, {'a': 0.0}\n", "not a state variable"),
        ("def reward(state):\n    return state.__class__, {}\n", "starting with '_'"),
        ("def reward(state):\n    while True:\n        pass\n", "while loops"),
        ("def reward(state):\n    return open('x'), {}\n", "I/O is not allowed"),
        ("def reward(state):\n    return eval('1'), {}\n", "dynamic code execution"),
        ("def reward(state):\n    return math.factorial(5), {}\n", "math.factorial"),
        ("def reward(state)\n    return 0.0, {}\n", "syntax error"),
        ("def reward(state):\n    return 1.0\n", "must return `total, components`"),
        ("def reward(state):\n    x = 1.0\n", "never returns"),
    ],
)
def test_bad_code_is_refused_with_a_reason(code: str, fragment: str) -> None:
    with pytest.raises(RewardCodeError) as info:
        compile_reward(code)
    assert fragment in info.value.message


def test_error_carries_the_line_number() -> None:
    code = "def reward(state):\n    x = 1.0\n    y = open('f')\n    return x, {'x': x}\n"
    with pytest.raises(RewardCodeError) as info:
        compile_reward(code)
    assert info.value.lineno == 3
    assert str(info.value).startswith("line 3:")


@pytest.mark.parametrize(
    ("body", "fragment"),
    [
        ("return float('nan'), {'a': float('nan')}", "NaN"),
        ("return 1e300, {'a': 1e300}", "beyond the limit"),
        ("return 1.0, {'a': 2.0}", "differs from the sum"),
        ("return 1.0, [1.0]", "must be a dict"),
        ("return 1.0, {}", "between 1 and"),
        ("return 1.0, {1: 1.0}", "component names"),
        ("return True, {'a': True}", "must be a float, got bool"),
        ("return 1.0 / (state.speed - state.speed), {'a': 0.0}", "ZeroDivisionError"),
    ],
)
def test_bad_results_raise_runtime_error(state: RewardState, body: str, fragment: str) -> None:
    program = compile_reward(f"def reward(state):\n    {body}\n")
    with pytest.raises(RewardRuntimeError) as info:
        program(state)
    assert fragment in str(info.value)


def test_runtime_error_names_the_line(state: RewardState) -> None:
    code = "def reward(state):\n    x = 1.0\n    y = x / 0.0\n    return y, {'y': y}\n"
    with pytest.raises(RewardRuntimeError) as info:
        compile_reward(code)(state)
    assert info.value.lineno == 3


def test_state_must_be_a_reward_state() -> None:
    program = compile_reward(GOOD)
    with pytest.raises(RewardRuntimeError, match="RewardState"):
        program({"speed": 1.0})  # type: ignore[arg-type]


def test_state_is_read_only_even_when_aliased(state: RewardState) -> None:
    code = "def reward(state):\n    s = state\n    x = s.speed\n    return x, {'x': x}\n"
    assert compile_reward(code)(state)[0] == state.speed
    code = "def reward(state):\n    state.speed = 1.0\n    return 1.0, {'x': 1.0}\n"
    with pytest.raises(RewardCodeError, match="read-only"):
        compile_reward(code)


def test_budget_stops_runaway_work_per_call(state: RewardState) -> None:
    code = """
def reward(state):
    n = 0.0
    for i in range(5000):
        for j in range(5000):
            n += 1.0
    return n, {"n": n}
"""
    program = compile_reward(code)
    with pytest.raises(RewardRuntimeError, match="loop iterations"):
        program(state)
    # the budget is per call: a cheap call afterwards is unaffected
    cheap = compile_reward("def reward(state):\n    return 1.0, {'a': 1.0}\n")
    assert cheap(dataclasses.replace(state, step=1)) == (1.0, {"a": 1.0})


def test_non_plain_state_values_are_an_environment_error(state: RewardState) -> None:
    import numpy as np
    from learningflow.reward import SandboxEnvironmentError

    program = compile_reward("def reward(state):\n    x = 0.1 * state.speed\n    return x, {'x': x}\n")
    bad = dataclasses.replace(state, speed=np.float64(3.0))
    with pytest.raises(SandboxEnvironmentError, match="RewardState.speed holds a numpy.float64"):
        program(bad)
    # fields the code does not read are not its concern
    assert program(dataclasses.replace(state, front_gap=np.float64(3.0)))[0] == pytest.approx(0.1 * state.speed)


def test_isinstance_accepts_the_builtin_type_names(state: RewardState) -> None:
    code = (
        "def reward(state):\n"
        "    c = {'a': 1.0}\n"
        "    ok = isinstance(c, dict) and isinstance(state.density, (str, list)) and isinstance(1.0, float)\n"
        "    x = 1.0 if ok else 0.0\n"
        "    return x, {'x': x}\n"
    )
    assert compile_reward(code)(state)[0] == 1.0


def test_every_problem_is_listed_root_cause_first() -> None:
    code = "def reward(state):\n    x = open('f').read()\n    while x:\n        pass\n    return 1.0, {'a': 1.0}\n"
    with pytest.raises(RewardCodeError) as info:
        compile_reward(code)
    message = info.value.message
    assert message.startswith("`open` is not available: I/O is not allowed")
    assert "line 2: attribute `.read` is not allowed" in message
    assert "line 3: while loops are not allowed" in message


def test_star_arguments_in_calls_still_work(state: RewardState) -> None:
    code = "def reward(state):\n    xs = [0.5, 0.25]\n    m = max(*xs)\n    return m, {'m': m}\n"
    assert compile_reward(code)(state) == (0.5, {"m": 0.5})


def test_runtime_error_text_is_kept_short(state: RewardState) -> None:
    code = "def reward(state):\n    d = {}\n    x = d['k' * 4000]\n    return x, {'x': x}\n"
    with pytest.raises(RewardRuntimeError, match="KeyError") as info:
        compile_reward(code)(state)
    assert len(str(info.value)) < 400


def test_main_block_after_the_function_is_named_plainly() -> None:
    code = "def reward(state):\n    return 1.0, {'a': 1.0}\n\nif __name__ == '__main__':\n    print(reward(None))\n"
    with pytest.raises(RewardCodeError, match="found an `if` block") as info:
        compile_reward(code)
    assert info.value.lineno == 4


def test_pow_builtin_is_guarded(state: RewardState) -> None:
    ok = compile_reward("def reward(state):\n    x = pow(state.speed, 2)\n    return x, {'x': x}\n")
    assert ok(state)[0] == pytest.approx(state.speed**2)
    bomb = compile_reward("def reward(state):\n    x = pow(10, 10**6)\n    return 1.0, {'x': 1.0}\n")
    with pytest.raises(RewardRuntimeError, match="integer power"):
        bomb(state)
