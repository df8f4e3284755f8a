"""Runtime guards and curated globals of one reward program: bounded work, allowlisted attributes."""

from __future__ import annotations

import builtins
import math
import operator
from collections.abc import Callable, Iterable, Iterator
from typing import Any

import numpy as np
from RestrictedPython.Guards import guarded_iter_unpack_sequence, guarded_unpack_sequence

from learningflow.reward.errors import RewardRuntimeError
from learningflow.reward.policy import (
    DICT_METHODS,
    LIST_METHODS,
    MATH_NAMES,
    MAX_INT_BITS,
    MAX_RANGE,
    MAX_SEQUENCE,
    MAX_WORK,
    NP_NAMES,
    SAFE_BUILTINS,
    STATE_FIELDS,
)
from learningflow.sim.reward_state import RewardState


class Namespace:
    """A read-only bag of allowlisted functions standing in for a module (`math`, `np`)."""

    __slots__ = ("_label", "_names", "__dict__")

    def __init__(self, label: str, members: dict[str, Any]) -> None:
        object.__setattr__(self, "_label", label)
        object.__setattr__(self, "_names", frozenset(members))
        self.__dict__.update(members)

    def __setattr__(self, name: str, value: object) -> None:
        raise RewardRuntimeError(f"{self._label} is read-only")

    def __repr__(self) -> str:
        return f"<sandboxed {self._label}>"


MATH = Namespace("math", {n: getattr(math, n) for n in MATH_NAMES})


def _scalar_np(name: str, fn: Callable[..., Any]) -> Callable[..., Any]:
    """A numpy function that returns a plain float (or bool) and refuses to return arrays.

    Keeping numpy objects out of reward code keeps `np.float64 * list` (an array as big as the
    list) and array arithmetic out of it too: every value the code holds is a Python value.
    """

    def wrapped(*args: Any, **kwargs: Any) -> Any:
        result = fn(*args, **kwargs)
        t = type(result)
        if t is np.float64 or (isinstance(result, np.number) and not isinstance(result, np.complexfloating)):
            return float(result)
        if t is np.bool_:
            return bool(result)
        if t is np.ndarray and result.ndim == 0 and result.dtype.kind in "fiub":
            return result.item() if result.dtype.kind == "b" else float(result)
        raise RewardRuntimeError(
            f"np.{name} returned {'an array' if t is np.ndarray else t.__name__}; numpy in reward "
            f"code works on single numbers: apply np.{name} to one value at a time"
        )

    wrapped.__name__ = name
    return wrapped


NP = Namespace("np", {n: _scalar_np(n, f) if callable(f := getattr(np, n)) else f for n in NP_NAMES})

_SEQUENCES = (str, list, tuple, bytes)
# Iterables whose length is fixed while a loop runs over them (a dict raises if resized).
_FIXED_SIZE = frozenset(
    {tuple, str, bytes, range, dict, set, frozenset, type({}.keys()), type({}.values()), type({}.items())}
)
_ALLOWED_ATTRS: dict[type, frozenset[str]] = {
    RewardState: STATE_FIELDS,
    dict: DICT_METHODS,
    list: LIST_METHODS,
}
_INPLACE: dict[str, Callable[[Any, Any], Any]] = {
    "+=": operator.add, "-=": operator.sub, "*=": operator.mul, "/=": operator.truediv,
    "//=": operator.floordiv, "%=": operator.mod, "**=": operator.pow,
    "&=": operator.and_, "|=": operator.or_, "^=": operator.xor,
}  # fmt: skip


class Budget:
    """Work left in the current call: loop iterations plus elements built; reset before each call.

    One per program, so a RewardProgram must not be called from two threads at once.
    """

    __slots__ = ("left",)

    def __init__(self) -> None:
        self.left = MAX_WORK

    def charge(self, n: int) -> None:
        self.left -= n
        if self.left < 0:
            raise RewardRuntimeError(
                f"reward code did more than {MAX_WORK} loop iterations / built elements in one "
                "call; a reward runs every step, keep it to a few arithmetic operations"
            )


def make_globals(budget: Budget) -> dict[str, Any]:
    """The only globals reward code sees: curated builtins, math, np and the RestrictedPython hooks."""

    def _getattr_(obj: object, name: str) -> Any:
        t = type(obj)
        allowed = obj._names if t is Namespace else _ALLOWED_ATTRS.get(t)  # type: ignore[attr-defined]
        if allowed is None or name not in allowed:
            raise RewardRuntimeError(f"attribute `.{name}` of a {t.__name__} is not accessible")
        return getattr(obj, name)

    def _write_(obj: Any) -> Any:
        if type(obj) is dict or type(obj) is list:
            return obj
        raise RewardRuntimeError(f"a {type(obj).__name__} cannot be modified; use a local dict")

    def _counted(obj: Iterable[Any]) -> Iterator[Any]:
        for item in obj:
            budget.left -= 1
            if budget.left < 0:
                budget.charge(0)
            yield item

    def _getiter_(obj: Iterable[Any]) -> Iterator[Any]:
        if type(obj) in _FIXED_SIZE:  # cannot grow while iterated: charge its length up front
            budget.left -= len(obj)  # type: ignore[arg-type]
            if budget.left < 0:
                budget.charge(0)
            return iter(obj)
        return _counted(obj)  # lists can grow under the loop, generators are lazy: count each

    def _sized(result: Any) -> Any:
        if isinstance(result, _SEQUENCES):
            n = len(result)
            if n > MAX_SEQUENCE:
                raise RewardRuntimeError(
                    f"reward code built a sequence of {n} elements (limit {MAX_SEQUENCE}); "
                    "rewards are scalars, do not repeat or concatenate sequences"
                )
            budget.charge(n)
        elif type(result) is int and result.bit_length() > MAX_INT_BITS:
            raise RewardRuntimeError(f"integer with {result.bit_length()} bits (limit {MAX_INT_BITS}); use floats")
        return result

    def _mul_(a: Any, b: Any) -> Any:
        ta, tb = type(a), type(b)
        if ta is float or tb is float:
            return a * b
        if isinstance(a, _SEQUENCES) or isinstance(b, _SEQUENCES):
            count = b if isinstance(a, _SEQUENCES) else a
            other = a if isinstance(a, _SEQUENCES) else b
            if isinstance(count, int) and count * len(other) > MAX_SEQUENCE:
                raise RewardRuntimeError(
                    f"sequence repetition to {count * len(other)} elements (limit {MAX_SEQUENCE}); "
                    "rewards are scalars, do not build big lists or strings"
                )
        if ta is int and tb is int and a.bit_length() + b.bit_length() > MAX_INT_BITS:
            raise RewardRuntimeError(f"integer product over {MAX_INT_BITS} bits; use floats")
        return _sized(a * b)

    def _add_(a: Any, b: Any) -> Any:
        if type(a) is float or type(b) is float:
            return a + b
        if isinstance(a, _SEQUENCES) and isinstance(b, _SEQUENCES):
            if len(a) + len(b) > MAX_SEQUENCE:
                raise RewardRuntimeError(
                    f"concatenation to {len(a) + len(b)} elements (limit {MAX_SEQUENCE}); "
                    "rewards are scalars, do not build big lists or strings"
                )
            return _sized(a + b)
        return a + b

    def _pow_(a: Any, b: Any) -> Any:
        if type(a) is int and type(b) is int and b > 0 and abs(a) > 1:
            if a.bit_length() * b > MAX_INT_BITS:
                raise RewardRuntimeError(f"integer power {a.bit_length()}-bit ** {b} is too large; use float math")
        return a**b

    def _mod_(a: Any, b: Any) -> Any:
        if isinstance(a, str | bytes):
            raise RewardRuntimeError("string formatting with % is not allowed; use constant strings")
        return a % b

    ops = {"*=": _mul_, "+=": _add_, "**=": _pow_, "%=": _mod_}

    def _inplacevar_(op: str, x: Any, y: Any) -> Any:
        fn = ops.get(op) or _INPLACE.get(op)
        if fn is None:
            raise RewardRuntimeError(f"operator {op} is not allowed")
        return fn(x, y)

    def _range(*args: int) -> range:
        r = range(*args)
        if len(r) > MAX_RANGE:
            raise RewardRuntimeError(f"range() of {len(r)} elements (limit {MAX_RANGE}); reward code runs every step")
        budget.charge(len(r))
        return r

    def _round(x: Any, ndigits: int | None = None) -> Any:
        if ndigits is not None and (type(ndigits) is not int or abs(ndigits) > 15):
            raise RewardRuntimeError("round(x, ndigits) needs an int ndigits within [-15, 15]")
        return round(x, ndigits)

    def _sum(values: Iterable[Any], start: Any = 0) -> Any:
        if type(start) not in (int, float):
            raise RewardRuntimeError("sum() start must be a number; rewards are scalars")
        return sum(values, start)

    def _getslice_(obj: Any, index: Any) -> Any:
        return _sized(obj[index])

    def _apply_(fn: Callable[..., Any], *args: Any, **kwargs: Any) -> Any:
        return fn(*args, **kwargs)

    def _copying(fn: Callable[..., Any]) -> Callable[..., Any]:
        def wrapped(*args: Any, **kwargs: Any) -> Any:
            result = fn(*args, **kwargs)
            budget.charge(len(result))
            return result

        wrapped.__name__ = fn.__name__
        return wrapped

    copying = {t: _copying(t) for t in (list, tuple, dict, sorted, str)}
    as_type = {wrapper: t for t, wrapper in copying.items() if isinstance(t, type)}

    def _isinstance(obj: object, classes: Any) -> bool:
        if type(classes) is tuple:
            return isinstance(obj, tuple(as_type.get(c, c) for c in classes))
        return isinstance(obj, as_type.get(classes, classes))

    curated: dict[str, Any] = {name: getattr(builtins, name) for name in SAFE_BUILTINS}

    def _pow(base: Any, exp: Any) -> Any:
        return _pow_(base, exp)  # two-argument pow only: pow(a, b, mod) is not a reward's business

    curated.update(range=_range, round=_round, sum=_sum, isinstance=_isinstance, pow=_pow)
    curated.update({t.__name__: wrapper for t, wrapper in copying.items()})
    return {
        "__builtins__": curated,
        "__name__": "reward_sandbox",
        "math": MATH,
        "np": NP,
        "_rawsum_": sum,
        "_getattr_": _getattr_,
        "_getitem_": operator.getitem,
        "_getslice_": _getslice_,
        "_apply_": _apply_,
        "_write_": _write_,
        "_getiter_": _getiter_,
        "_iter_unpack_sequence_": guarded_iter_unpack_sequence,
        "_unpack_sequence_": guarded_unpack_sequence,
        "_inplacevar_": _inplacevar_,
        "_mul_": _mul_,
        "_add_": _add_,
        "_pow_": _pow_,
        "_mod_": _mod_,
    }
