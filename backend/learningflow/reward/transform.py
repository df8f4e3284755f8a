"""AST rewrites around RestrictedPython: tidy and mark before it, guards and fast paths after it.

RestrictedPython turns attribute, item, iteration and unpacking into hook calls. Where the
hook would provably change nothing (a state field, `math.sqrt`, a local dict, a float product)
the call is undone, so a typical reward runs at nearly plain-Python speed; everything else
keeps its hook, and `*`, `+`, `**`, `%` that might build sequences or huge ints get a guard.
"""

from __future__ import annotations

import ast
import copy

from RestrictedPython.transformer import RestrictingNodeTransformer

from learningflow.reward.errors import RewardCodeError
from learningflow.reward.infer import bound_names, mark
from learningflow.reward.policy import DICT_METHODS, MATH_NAMES, NP_NAMES, STATE_FIELDS

_MODULE_ATTRS = {"math": frozenset(MATH_NAMES), "np": frozenset(NP_NAMES)}
_GUARDS = {ast.Mult: "_mul_", ast.Add: "_add_", ast.Pow: "_pow_", ast.Mod: "_mod_"}


class _Tidy(ast.NodeTransformer):
    """Drop annotations (they would be evaluated) and spell `x += v` as `x = x + v`."""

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
        load = copy.deepcopy(node.target)
        load.ctx = ast.Load()
        value = ast.copy_location(ast.BinOp(left=load, op=node.op, right=node.value), node)
        return ast.copy_location(ast.Assign(targets=[node.target], value=value), node)


def dict_locals(function: ast.FunctionDef) -> frozenset[str]:
    """Local names bound only ever to a dict display/comprehension or `dict(...)`: always dicts."""
    simple, other = bound_names(function)

    def is_dict(value: ast.expr) -> bool:
        return isinstance(value, ast.Dict | ast.DictComp) or (
            isinstance(value, ast.Call) and isinstance(value.func, ast.Name) and value.func.id == "dict"
        )

    return frozenset(n for n, values in simple.items() if n not in other and all(map(is_dict, values)))


class _Guard(ast.NodeTransformer):
    """After RestrictedPython: guard unmarked arithmetic, undo hooks that provably change nothing."""

    def __init__(self, param: str, dicts: frozenset[str]) -> None:
        self.param = param
        self.dicts = dicts

    def visit_BinOp(self, node: ast.BinOp) -> ast.AST:
        self.generic_visit(node)
        guard = _GUARDS.get(type(node.op))
        if guard is None or getattr(node, "lf_native", False):
            return node
        call = ast.Call(func=ast.Name(guard, ast.Load()), args=[node.left, node.right], keywords=[])
        return ast.copy_location(call, node)

    def visit_Call(self, node: ast.Call) -> ast.AST:
        self.generic_visit(node)
        func = node.func
        if not isinstance(func, ast.Name):
            return node
        name, args = func.id, node.args
        if name == "sum" and len(args) == 1 and not node.keywords:
            func.id = "_rawsum_"  # one-argument sum starts at 0: it cannot concatenate sequences
        elif name == "_getitem_":
            if _has_slice(args[1]):
                func.id = "_getslice_"  # a slice copies: count its elements against the budget
            else:  # plain indexing returns an existing object; the hook would only add a call
                return ast.copy_location(ast.Subscript(value=args[0], slice=args[1], ctx=ast.Load()), node)
        elif name == "_write_" and _is_name_in(args[0], self.dicts):
            return args[0]  # writing items of a local dict is always allowed
        elif name == "_iter_unpack_sequence_":
            # `for a, b in x`: unpacking a fixed number of targets needs no guard; counting does.
            return ast.copy_location(
                ast.Call(func=ast.Name("_getiter_", ast.Load()), args=[args[0]], keywords=[]), node
            )
        elif name == "_unpack_sequence_":
            return args[0]  # `a, b = x`: Python unpacks at most len(targets) + 1 items
        elif name == "_getattr_" and len(args) == 2:
            return self._attribute(node, args[0], args[1])
        return node

    def _attribute(self, node: ast.Call, obj: ast.expr, attr: ast.expr) -> ast.AST:
        if not (isinstance(obj, ast.Name) and isinstance(attr, ast.Constant)):
            return node
        # The parameter, the module names and local dicts are never rebound to anything else
        # (the validator refuses it), so their attributes are known: plain access is safe.
        if obj.id in self.dicts:
            known: frozenset[str] | None = DICT_METHODS
        elif obj.id == self.param:
            known = STATE_FIELDS
        else:
            known = _MODULE_ATTRS.get(obj.id)
        if known is not None and attr.value in known:
            return ast.copy_location(ast.Attribute(value=obj, attr=attr.value, ctx=ast.Load()), node)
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
    mark(function, param)
    errors: list[str] = []
    RestrictingNodeTransformer(errors, [], {}).visit(tree)
    if errors:
        raise RewardCodeError("RestrictedPython refused the code: " + "; ".join(errors))
    tree = _Guard(param, dicts).visit(tree)
    return ast.fix_missing_locations(tree)
