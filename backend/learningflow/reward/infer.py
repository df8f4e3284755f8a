"""Static kinds of reward expressions, to leave provably harmless arithmetic unguarded (it is hot).

A kind is a pair: `scalar` (a real number) and `nsn` (never a Python sequence and never a
Python int, e.g. a float, or the result of float arithmetic on an unknown operand). `float * x` can then neither
repeat a sequence nor grow an integer, whatever `x` is, so it needs no runtime guard.
"""

from __future__ import annotations

import ast
from dataclasses import dataclass

from learningflow.reward.policy import STATE_FIELD_TYPES


@dataclass(frozen=True)
class Kind:
    scalar: bool
    nsn: bool

    def meet(self, other: Kind) -> Kind:
        return Kind(self.scalar and other.scalar, self.nsn and other.nsn)


FLOAT = Kind(True, True)
NUMBER = Kind(True, False)  # int, bool, or float: a scalar that may be a Python int
FLOATISH = Kind(False, True)  # float arithmetic on something unknown: a float, or an error
UNKNOWN = Kind(False, False)

_MATH_INT = frozenset({"floor", "ceil", "trunc", "isfinite", "isnan", "isinf"})
_NUMBER_BUILTINS = frozenset({"int", "round", "len", "bool"})


def bound_names(function: ast.FunctionDef) -> tuple[dict[str, list[ast.expr]], set[str]]:
    """Values assigned to each simple local, and the names bound any other way (loops, unpacking)."""
    simple: dict[str, list[ast.expr]] = {}
    other: set[str] = set()
    for node in ast.walk(function):
        if isinstance(node, ast.Assign) and len(node.targets) == 1 and isinstance(node.targets[0], ast.Name):
            simple.setdefault(node.targets[0].id, []).append(node.value)
            continue
        targets: list[ast.AST] = []
        if isinstance(node, ast.Assign):
            targets = list(node.targets)
        elif isinstance(node, ast.AugAssign | ast.AnnAssign | ast.For | ast.comprehension):
            targets = [node.target]
        for target in targets:
            other.update(n.id for n in ast.walk(target) if isinstance(n, ast.Name) and isinstance(n.ctx, ast.Store))
    return simple, other


class Kinds:
    """Kinds of the locals of one function (greatest fixpoint over its assignments)."""

    def __init__(self, function: ast.FunctionDef, param: str) -> None:
        self.param = param
        simple, other = bound_names(function)
        self.env: dict[str, Kind] = {n: FLOAT for n in simple if n not in other}
        changed = True
        while changed:
            changed = False
            for name in list(self.env):
                kind = FLOAT
                for value in simple[name]:
                    kind = kind.meet(self.of(value))
                if kind != self.env[name]:
                    self.env[name] = kind
                    changed = True

    def of(self, node: ast.AST) -> Kind:
        """The kind of an expression of the (untransformed) reward code."""
        if isinstance(node, ast.Constant):
            if type(node.value) is float:
                return FLOAT
            return NUMBER if type(node.value) in (int, bool) else UNKNOWN
        if isinstance(node, ast.Name):
            return self.env.get(node.id, UNKNOWN)
        if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name):
            owner = node.value.id
            if owner == self.param:
                return {"float": FLOAT, "int": NUMBER, "bool": NUMBER}.get(
                    STATE_FIELD_TYPES.get(node.attr, ""), UNKNOWN
                )
            if owner in ("math", "np") and node.attr in ("pi", "e", "tau", "inf"):
                return FLOAT
            return UNKNOWN
        if isinstance(node, ast.Call):
            return self._call(node)
        if isinstance(node, ast.BinOp):
            left, right = self.of(node.left), self.of(node.right)
            if isinstance(node.op, ast.Div):
                return Kind(left.scalar and right.scalar, True)
            if isinstance(node.op, ast.Add | ast.Sub | ast.Mult | ast.Pow | ast.Mod | ast.FloorDiv):
                return Kind(left.scalar and right.scalar, left.nsn or right.nsn)
            return UNKNOWN
        if isinstance(node, ast.UnaryOp):
            if isinstance(node.op, ast.Not):
                return NUMBER
            return self.of(node.operand) if isinstance(node.op, ast.USub | ast.UAdd) else UNKNOWN
        if isinstance(node, ast.IfExp):
            return self.of(node.body).meet(self.of(node.orelse))
        if isinstance(node, ast.BoolOp):
            kind = FLOAT
            for value in node.values:
                kind = kind.meet(self.of(value))
            return kind
        if isinstance(node, ast.Compare):
            operands = [node.left, *node.comparators]
            return NUMBER if all(self.of(o).scalar for o in operands) else UNKNOWN
        return UNKNOWN

    def _call(self, node: ast.Call) -> Kind:
        func = node.func
        if isinstance(func, ast.Attribute) and isinstance(func.value, ast.Name):
            if func.value.id == "np":  # the sandbox's np returns plain floats (bool for isfinite)
                return NUMBER if func.attr == "isfinite" else FLOAT
            if func.value.id == "math":
                return NUMBER if func.attr in _MATH_INT else FLOAT
            return UNKNOWN
        if not isinstance(func, ast.Name) or node.keywords:
            return UNKNOWN
        args = node.args
        if func.id == "float":
            return FLOAT
        if func.id in _NUMBER_BUILTINS:
            return NUMBER
        if func.id == "abs" and len(args) == 1:
            return self.of(args[0])
        if func.id in ("min", "max") and len(args) >= 2 and not any(isinstance(a, ast.Starred) for a in args):
            kind = FLOAT
            for a in args:
                kind = kind.meet(self.of(a))
            return kind
        return UNKNOWN


def mark(function: ast.FunctionDef, param: str) -> None:
    """Set `lf_native` on every BinOp: True where the operation needs no runtime guard."""
    kinds = Kinds(function, param)
    for node in ast.walk(function):
        if isinstance(node, ast.BinOp):
            left, right = kinds.of(node.left), kinds.of(node.right)
            if isinstance(node.op, ast.Mult | ast.Pow):
                native = left.nsn or right.nsn
            elif isinstance(node.op, ast.Add):
                native = left.nsn or right.nsn or left.scalar or right.scalar
            elif isinstance(node.op, ast.Mod):
                native = left.nsn or left.scalar
            else:
                native = True
            node.lf_native = native  # type: ignore[attr-defined]
