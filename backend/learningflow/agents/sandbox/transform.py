"""AST rewrites around RestrictedPython: tidy before it, insert size guards and fast paths after it."""

from __future__ import annotations

import ast
import copy

from RestrictedPython.transformer import RestrictingNodeTransformer

from learningflow.agents.sandbox.errors import RewardCodeError
from learningflow.agents.sandbox.policy import (
    DICT_METHODS,
    MATH_NAMES,
    NP_NAMES,
    NUMERIC_STATE_FIELDS,
    STATE_FIELDS,
)

_MODULE_ATTRS = {"math": frozenset(MATH_NAMES), "np": frozenset(NP_NAMES)}


class _Tidy(ast.NodeTransformer):
    """Drop annotations (they would be evaluated) and spell `d[k] += v` as `d[k] = d[k] + v`."""

    def visit_FunctionDef(self, node: ast.FunctionDef) -> ast.AST:
        node.returns = None
        for arg in node.args.args:
            arg.annotation = None
        self.generic_visit(node)
        return node

    def visit_AnnAssign(self, node: ast.AnnAssign) -> ast.AST:
        assert node.value is not None  # refused by the validator
        new = ast.Assign(targets=[node.target], value=node.value)
        return ast.copy_location(new, node)

    def visit_AugAssign(self, node: ast.AugAssign) -> ast.AST:
        self.generic_visit(node)
        if not isinstance(node.target, ast.Subscript):
            return node
        load = copy.deepcopy(node.target)
        load.ctx = ast.Load()
        value = ast.BinOp(left=load, op=node.op, right=node.value)
        new = ast.Assign(targets=[node.target], value=ast.copy_location(value, node))
        return ast.copy_location(new, node)


def _is_float_const(node: ast.AST) -> bool:
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub | ast.UAdd):
        node = node.operand
    return isinstance(node, ast.Constant) and type(node.value) is float


def _is_number(node: ast.AST, param: str) -> bool:
    """A numeric literal or a numeric state field: `x + <this>` can never grow a sequence."""
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub | ast.UAdd):
        node = node.operand
    if isinstance(node, ast.Constant):
        return type(node.value) in (int, float)
    return (
        isinstance(node, ast.Attribute)
        and isinstance(node.value, ast.Name)
        and node.value.id == param
        and node.attr in NUMERIC_STATE_FIELDS
    )


def dict_locals(function: ast.FunctionDef) -> frozenset[str]:
    """Local names bound only ever to a dict display/comprehension or `dict(...)`: always dicts."""
    dicts: set[str] = set()
    other: set[str] = set()
    for node in ast.walk(function):
        if isinstance(node, ast.Assign) and len(node.targets) == 1 and isinstance(node.targets[0], ast.Name):
            value = node.value
            is_dict = isinstance(value, ast.Dict | ast.DictComp) or (
                isinstance(value, ast.Call) and isinstance(value.func, ast.Name) and value.func.id == "dict"
            )
            (dicts if is_dict else other).add(node.targets[0].id)
    for node in ast.walk(function):  # every other binding: for targets, unpacking, aug-assign...
        if isinstance(node, ast.AugAssign | ast.AnnAssign | ast.For | ast.comprehension):
            other.update(_stored_names(node.target))
        elif isinstance(node, ast.Assign) and not (len(node.targets) == 1 and isinstance(node.targets[0], ast.Name)):
            for target in node.targets:
                other.update(_stored_names(target))
    return frozenset(dicts - other)


def _stored_names(target: ast.AST) -> set[str]:
    return {n.id for n in ast.walk(target) if isinstance(n, ast.Name) and isinstance(n.ctx, ast.Store)}


class _Guard(ast.NodeTransformer):
    """Route `*`, `+`, `**`, `%` through size guards unless provably numeric; unguard known attributes."""

    def __init__(self, param: str, dicts: frozenset[str]) -> None:
        self.param = param
        self.dicts = dicts

    def _call(self, name: str, node: ast.BinOp) -> ast.AST:
        call = ast.Call(func=ast.Name(name, ast.Load()), args=[node.left, node.right], keywords=[])
        return ast.copy_location(call, node)

    def visit_Call(self, node: ast.Call) -> ast.AST:
        self.generic_visit(node)
        func = node.func
        if not isinstance(func, ast.Name):
            return node
        if func.id == "sum" and len(node.args) == 1 and not node.keywords:
            func.id = "_rawsum_"  # one-argument sum starts at 0: it cannot concatenate sequences
            return node
        if func.id == "_getitem_" and _has_slice(node.args[1]):
            func.id = "_getslice_"  # a slice copies: count its elements against the budget
            return node
        if func.id == "_write_" and _is_name_in(node.args[0], self.dicts):
            return node.args[0]  # writing items of a local dict is always allowed
        if not (func.id == "_getattr_" and len(node.args) == 2):
            return node
        obj, attr = node.args
        if not (isinstance(obj, ast.Name) and isinstance(attr, ast.Constant)):
            return node
        # The parameter and the module names are never rebound (the validator refuses it), so
        # their attribute sets are known statically: plain attribute access is safe and fast.
        if obj.id in self.dicts:
            known: frozenset[str] | None = DICT_METHODS
        elif obj.id == self.param:
            known = STATE_FIELDS
        else:
            known = _MODULE_ATTRS.get(obj.id)
        if known is not None and attr.value in known:
            new = ast.Attribute(value=obj, attr=attr.value, ctx=ast.Load())
            return ast.copy_location(new, node)
        return node

    def visit_BinOp(self, node: ast.BinOp) -> ast.AST:
        self.generic_visit(node)
        left, right, op = node.left, node.right, node.op
        if isinstance(op, ast.Mult) and not (_is_float_const(left) or _is_float_const(right)):
            return self._call("_mul_", node)
        if isinstance(op, ast.Add) and not (_is_number(left, self.param) or _is_number(right, self.param)):
            return self._call("_add_", node)
        if isinstance(op, ast.Pow) and not (_is_float_const(left) or _is_float_const(right)):
            return self._call("_pow_", node)
        if isinstance(op, ast.Mod) and not _is_number(left, self.param):
            return self._call("_mod_", node)
        return node


def _has_slice(node: ast.AST) -> bool:
    return isinstance(node, ast.Slice) or (
        isinstance(node, ast.Tuple) and any(isinstance(e, ast.Slice) for e in node.elts)
    )


def _is_name_in(node: ast.AST, names: frozenset[str]) -> bool:
    return isinstance(node, ast.Name) and node.id in names


def restrict(tree: ast.Module, function: ast.FunctionDef, param: str) -> ast.Module:
    """Apply RestrictedPython's policy between the two rewrites; its complaints become RewardCodeError."""
    tree = _Tidy().visit(tree)
    dicts = dict_locals(function)
    errors: list[str] = []
    RestrictingNodeTransformer(errors, [], {}).visit(tree)
    if errors:
        raise RewardCodeError("RestrictedPython refused the code: " + "; ".join(errors))
    tree = _Guard(param, dicts).visit(tree)
    return ast.fix_missing_locations(tree)
