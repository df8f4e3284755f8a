"""What reward code may touch, and the resource limits every call and dry run enforce."""

from __future__ import annotations

import dataclasses

from learningflow.sim.reward_state import RewardState

STATE_FIELDS: frozenset[str] = frozenset(f.name for f in dataclasses.fields(RewardState))
# declared type of each field ("float", "int", "bool", "str"); the simulator fills them so
STATE_FIELD_TYPES: dict[str, str] = {
    f.name: f.type if isinstance(f.type, str) else f.type.__name__ for f in dataclasses.fields(RewardState)
}

MATH_NAMES: tuple[str, ...] = (
    "pi", "e", "tau", "inf",
    "sqrt", "exp", "expm1", "log", "log1p", "log10", "log2", "pow",
    "sin", "cos", "tan", "asin", "acos", "atan", "atan2", "tanh", "sinh", "cosh", "hypot",
    "fabs", "floor", "ceil", "copysign", "isfinite", "isnan", "isinf", "radians", "degrees",
)  # fmt: skip
NP_NAMES: tuple[str, ...] = (
    "pi", "e",
    "clip", "tanh", "exp", "sqrt", "abs", "minimum", "maximum", "log", "log1p", "sign",
    "square", "sin", "cos", "arctan2", "hypot", "isfinite",
)  # fmt: skip
DICT_METHODS: frozenset[str] = frozenset({"get", "items", "keys", "values"})
LIST_METHODS: frozenset[str] = frozenset({"append", "index", "count"})
METHOD_NAMES: frozenset[str] = DICT_METHODS | LIST_METHODS

SAFE_BUILTINS: tuple[str, ...] = (
    "abs", "min", "max", "sum", "len", "round", "float", "int", "bool", "str",
    "range", "enumerate", "zip", "sorted", "any", "all", "dict", "list", "tuple",
    "isinstance", "pow", "True", "False", "None",
)  # fmt: skip
MODULE_NAMES: tuple[str, ...] = ("math", "np")

# Names people (and models) reach for, with the reason they are refused.
FORBIDDEN_NAMES: dict[str, str] = {
    **dict.fromkeys(
        ("open", "input", "print", "breakpoint", "help", "exit", "quit"),
        "I/O is not allowed in reward code; return every quantity you want to see as a component",
    ),
    **dict.fromkeys(
        ("eval", "exec", "compile", "__import__"),
        "dynamic code execution is not allowed; write the expression directly",
    ),
    **dict.fromkeys(
        (
            "getattr",
            "setattr",
            "delattr",
            "hasattr",
            "vars",
            "dir",
            "globals",
            "locals",
            "type",
            "object",
            "super",
            "id",
            "memoryview",
            "classmethod",
            "staticmethod",
            "property",
        ),
        "introspection is not allowed; read the state as state.<field>",
    ),  # fmt: skip
}

MAX_CODE_CHARS = 20_000  # a reward function is a screenful, not a program
MAX_RANGE = 5_000  # elements of one range()
MAX_SEQUENCE = 5_000  # elements of one list/str/tuple built by * or +
MAX_WORK = 10_000  # loop iterations + elements built, per call (also bounds nesting depth)
MAX_INT_BITS = 4_096  # integers beyond this come from a runaway ** or *
MAX_COMPONENTS = 32
MAX_COMPONENT_NAME = 64  # characters
MAX_ABS_VALUE = 1e6  # |total| and |component|; PPO value learning breaks far below this
SUM_RTOL = 1e-6  # total == sum(components) within this relative tolerance
SUM_ATOL = 1e-9  # ... or this absolute tolerance near zero
