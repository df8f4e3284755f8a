"""Static kinds decide which hooks stay: provably numeric code runs unguarded, the rest does not."""

from __future__ import annotations

import ast

import pytest
from learningflow.reward import RewardRuntimeError, compile_reward
from learningflow.reward.infer import FLOAT, NUMBER, UNKNOWN, Kinds
from learningflow.reward.transform import dict_locals
from learningflow.sim.reward_state import RewardState


def _kinds(body: str) -> Kinds:
    fn = ast.parse(f"def reward(state):\n{body}").body[0]
    assert isinstance(fn, ast.FunctionDef)
    return Kinds(fn, "state")


def _names(code: str) -> set[str]:
    return set(compile_reward(code)._fn.__code__.co_names)


def test_float_locals_survive_loops_that_accumulate() -> None:
    kinds = _kinds("    t = 0.0\n    for i in range(3):\n        t = t + 0.5\n        u = t * i\n    return t, {}\n")
    assert kinds.env["t"] == FLOAT
    assert kinds.env["u"].nsn and not kinds.env["u"].scalar  # i is unknown: maybe an array, never a list


def test_ints_are_numbers_not_floats() -> None:
    kinds = _kinds("    n = state.step\n    m = n * 2\n    return 0.0, {}\n")
    assert kinds.env["n"] == NUMBER and kinds.env["m"] == NUMBER


def test_loop_targets_and_mixed_bindings_are_unknown() -> None:
    kinds = _kinds("    x = 0.5\n    for x in [[1.0]]:\n        pass\n    y = 0.5\n    y = [y]\n    return 0.0, {}\n")
    assert "x" not in kinds.env
    assert kinds.env["y"] == UNKNOWN


def test_float_arithmetic_has_no_guard_calls() -> None:
    code = (
        "def reward(state):\n"
        "    r = {}\n"
        "    v = state.speed / state.speed_limit\n"
        "    r['speed'] = 0.1 * v * v + np.clip(v, 0.0, 1.0)\n"
        "    r['n'] = state.n_vehicles + 1\n"
        "    return sum(r.values()), r\n"
    )
    names = _names(code)
    assert not names & {"_mul_", "_add_", "_pow_", "_getattr_", "_write_", "_getitem_", "sum"}
    assert "_rawsum_" in names


def test_unknown_products_keep_their_guard() -> None:
    code = "def reward(state):\n    k = state.n_vehicles\n    s = [0.0] * k\n    return 0.0, {'a': 0.0}\n"
    assert "_mul_" in _names(code)


def test_numpy_returns_plain_floats_and_refuses_arrays(state: RewardState) -> None:
    code = "def reward(state):\n    x = np.clip(state.speed, 0.0, 1.0)\n    return x, {'x': x}\n"
    total, _ = compile_reward(code)(state)
    assert type(total) is float
    code = "def reward(state):\n    a = np.exp([0.0] * 100)\n    return 0.0, {'a': 0.0}\n"
    with pytest.raises(RewardRuntimeError, match="np.exp returned an array"):
        compile_reward(code)(state)


def test_dict_locals() -> None:
    fn = ast.parse(
        "def reward(state):\n    a = {}\n    b = dict()\n    c = {}\n    c = [1]\n"
        "    d = {}\n    for d in []:\n        pass\n"
    ).body[0]
    assert isinstance(fn, ast.FunctionDef)
    assert dict_locals(fn) == frozenset({"a", "b"})


def test_aliased_state_still_goes_through_the_attribute_guard(state: RewardState) -> None:
    code = "def reward(state):\n    s = [state]\n    x = s[0].speed\n    y = s[0].keys\n    return x, {'x': x}\n"
    with pytest.raises(RewardRuntimeError, match="attribute `.keys` of a RewardState"):
        compile_reward(code)(state)
