"""Compiling checked reward code into a callable whose every result is validated."""

from __future__ import annotations

import ast
import dataclasses
import functools
import hashlib
import math
from collections.abc import Callable
from types import FunctionType, TracebackType

import numpy as np

from learningflow.reward.errors import RewardCodeError, RewardRuntimeError, SandboxEnvironmentError
from learningflow.reward.guards import Budget, make_globals
from learningflow.reward.isolation import refusal_hint
from learningflow.reward.policy import (
    MAX_ABS_VALUE,
    MAX_COMPONENT_NAME,
    MAX_COMPONENTS,
    MAX_WORK,
    STATE_FIELD_TYPES,
    SUM_ATOL,
    SUM_RTOL,
)
from learningflow.reward.transform import restrict
from learningflow.reward.validate import parse_and_validate
from learningflow.sim.reward_state import RewardState

FILENAME = "<reward>"
_NUMBER_TYPES = (int, float, np.integer, np.floating)


def code_hash(code: str) -> str:
    """The sha256 hex digest of reward code: the one identity for a reward version everywhere."""
    return hashlib.sha256(code.encode("utf-8")).hexdigest()


class RewardProgram:
    """Validated, compiled reward code: `program(state) -> (total, {name: value})`, checked per call."""

    __slots__ = ("code", "code_hash", "_fn", "_budget", "_plain_fields")

    def __init__(
        self, code: str, fn: FunctionType, budget: Budget, plain_fields: Callable[[RewardState], bool]
    ) -> None:
        self.code = code
        self.code_hash = code_hash(code)
        self._fn = fn
        self._budget = budget
        self._plain_fields = plain_fields

    def __call__(self, state: RewardState) -> tuple[float, dict[str, float]]:
        if type(state) is not RewardState:
            raise RewardRuntimeError(f"reward programs take a RewardState, got {type(state).__name__}")
        if not self._plain_fields(state):
            explain_field_types(state)
        self._budget.left = MAX_WORK
        try:
            result = self._fn(state)
        except RewardRuntimeError as exc:
            if exc.lineno is None:
                raise RewardRuntimeError(exc.message, _reward_line(exc.__traceback__)) from None
            raise
        except Exception as exc:  # the code's own failure, reported like a traceback line
            text = str(exc)
            text = text if len(text) <= 300 else text[:300] + "..."
            raise RewardRuntimeError(
                f"reward code raised {type(exc).__name__}: {text}{refusal_hint(exc)}", _reward_line(exc.__traceback__)
            ) from None
        return check_result(result)

    def __repr__(self) -> str:
        return f"RewardProgram(code_hash={self.code_hash[:12]}...)"


_PLAIN_TYPES = {"float": float, "int": int, "bool": bool, "str": str}


def _field_checker(function: ast.FunctionDef, param: str) -> Callable[[RewardState], bool]:
    """`state -> bool`: the fields this code reads hold exactly their declared Python type.

    The static kinds trust `state.speed` to be a float; a numpy or int value there (a simulator
    bug) would void that, so it is checked on every call, for the fields read, in one expression.
    """
    fields = sorted(
        {
            n.attr
            for n in ast.walk(function)
            if isinstance(n, ast.Attribute)
            and isinstance(n.value, ast.Name)
            and n.value.id == param
            and STATE_FIELD_TYPES.get(n.attr) in _PLAIN_TYPES
        }
    )
    if not fields:
        return lambda state: True
    # Field names come from the RewardState dataclass, never from the reward code.
    test = " and ".join(f"type(s.{f}) is {STATE_FIELD_TYPES[f]}" for f in fields)
    namespace: dict[str, object] = {"__builtins__": {"type": type, **_PLAIN_TYPES}}
    exec(f"def plain_fields(s):\n    return {test}\n", namespace)
    return namespace["plain_fields"]  # type: ignore[return-value]


def explain_field_types(state: RewardState) -> None:
    """Raise SandboxEnvironmentError naming the first field that is not its declared plain type."""
    for f in dataclasses.fields(RewardState):
        declared = _PLAIN_TYPES.get(STATE_FIELD_TYPES[f.name])
        value = getattr(state, f.name)
        if declared is not None and type(value) is not declared:
            raise SandboxEnvironmentError(
                f"RewardState.{f.name} holds a {type(value).__module__}.{type(value).__name__}, "
                f"declared {declared.__name__}: the simulator must fill reward states with plain "
                "Python values (this is not the reward code's fault)"
            )


def _reward_line(tb: TracebackType | None) -> int | None:
    lineno = None
    while tb is not None:
        if tb.tb_frame.f_code.co_filename == FILENAME:
            lineno = tb.tb_lineno
        tb = tb.tb_next
    return lineno


def _number(value: object, component: str | None = None) -> float:
    """`value` as a float within the limits, or RewardRuntimeError naming the component."""
    if type(value) is not float:
        what = "total" if component is None else f"component {component!r}"
        if type(value) is bool or not isinstance(value, _NUMBER_TYPES):
            hint = "; multiply it by a coefficient" if type(value) is bool else ""
            raise RewardRuntimeError(f"{what} must be a float, got {type(value).__name__}{hint}")
        value = float(value)  # type: ignore[arg-type]
    if -MAX_ABS_VALUE <= value <= MAX_ABS_VALUE:
        return value
    what = "total" if component is None else f"component {component!r}"
    if math.isnan(value):
        raise RewardRuntimeError(f"{what} is NaN; guard divisions and logs of zero or negatives")
    if math.isinf(value):
        raise RewardRuntimeError(f"{what} is infinite; guard divisions by zero and exp overflows")
    raise RewardRuntimeError(f"{what} is {value:.3g}, beyond the limit of +-{MAX_ABS_VALUE:.0e}; rescale the reward")


def check_result(result: object) -> tuple[float, dict[str, float]]:
    """(finite float, non-empty dict of str -> finite float) with total == sum(components)."""
    if type(result) is not tuple or len(result) != 2:
        got = f"a {len(result)}-tuple" if type(result) is tuple else type(result).__name__
        raise RewardRuntimeError(f"reward() must return (total, components), got {got}")
    total, components = result
    if type(components) is not dict:
        raise RewardRuntimeError(f"components must be a dict of name -> float, got {type(components).__name__}")
    n = len(components)
    if n == 0 or n > MAX_COMPONENTS:
        raise RewardRuntimeError(f"components has {n} entries; return between 1 and {MAX_COMPONENTS} named components")
    acc = 0.0
    for name, value in components.items():  # a plain loop beats map/set/min/max here
        if type(value) is not float:
            value = components[name] = _number(value, name)  # numpy/int -> float, or explain
        elif not -MAX_ABS_VALUE <= value <= MAX_ABS_VALUE:
            _number(value, name)  # raises with the reason
        if type(name) is not str or not 0 < len(name) <= MAX_COMPONENT_NAME:
            raise RewardRuntimeError(
                f"component names must be non-empty strings of at most {MAX_COMPONENT_NAME} "
                f"characters, got {str(name)[:80]!r}"
            )
        acc += value
    if type(total) is not float or not -MAX_ABS_VALUE <= total <= MAX_ABS_VALUE:
        total = _number(total)
    if total != acc and abs(total - acc) > SUM_RTOL * max(abs(total), abs(acc)) + SUM_ATOL:
        raise RewardRuntimeError(
            f"total {total:.6g} differs from the sum of the components {acc:.6g}; "
            "return `sum(components.values()), components`"
        )
    return total, components  # type: ignore[return-value]


@functools.lru_cache(maxsize=128)
def compile_reward(code: str) -> RewardProgram:
    """Validate and compile reward code (cached by text); raise RewardCodeError saying what to fix."""
    try:
        checked = parse_and_validate(code)
        tree = restrict(checked.tree, checked.function, checked.param)
        bytecode = compile(tree, FILENAME, "exec")
    except RewardCodeError:
        raise
    except RecursionError:
        raise RewardCodeError(
            "reward code is nested too deeply to check; split long expressions into variables"
        ) from None
    except (SyntaxError, ValueError) as exc:
        raise RewardCodeError(f"reward code does not compile: {exc}") from None
    budget = Budget()
    namespace = make_globals(budget)
    exec(bytecode, namespace)  # the module body is only `def reward` (checked above)
    fn = namespace.get("reward")
    if not isinstance(fn, FunctionType):
        raise RewardCodeError("no `def reward(state):` after compiling")
    return RewardProgram(code, fn, budget, _field_checker(checked.function, checked.param))
