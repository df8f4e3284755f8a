"""Static AST allowlist for reward code: every refusal names the line and what to write instead."""

from __future__ import annotations

import ast
from dataclasses import dataclass

from learningflow.reward.errors import RewardCodeError
from learningflow.reward.policy import (
    FORBIDDEN_NAMES,
    MATH_NAMES,
    MAX_CODE_CHARS,
    MAX_RANGE,
    METHOD_NAMES,
    MODULE_NAMES,
    NP_NAMES,
    SAFE_BUILTINS,
    STATE_FIELDS,
)

_ALLOWED_NODES: tuple[type[ast.AST], ...] = (
    ast.Module, ast.FunctionDef, ast.arguments, ast.arg, ast.Expr, ast.Assign, ast.AugAssign,
    ast.AnnAssign, ast.Return, ast.If, ast.For, ast.Break, ast.Continue, ast.Pass,
    ast.BoolOp, ast.BinOp, ast.UnaryOp, ast.IfExp, ast.Dict, ast.List, ast.Tuple, ast.Set,
    ast.ListComp, ast.DictComp, ast.SetComp, ast.GeneratorExp, ast.comprehension, ast.Compare,
    ast.Call, ast.keyword, ast.Constant, ast.Attribute, ast.Subscript, ast.Name, ast.Slice,
    ast.Starred, ast.Load, ast.Store,
    ast.Add, ast.Sub, ast.Mult, ast.Div, ast.FloorDiv, ast.Mod, ast.Pow,
    ast.BitAnd, ast.BitOr, ast.BitXor, ast.And, ast.Or, ast.Not, ast.USub, ast.UAdd,
    ast.Eq, ast.NotEq, ast.Lt, ast.LtE, ast.Gt, ast.GtE, ast.Is, ast.IsNot, ast.In, ast.NotIn,
)  # fmt: skip

_REFUSED_NODES: dict[type[ast.AST], str] = {
    ast.Import: "imports are not allowed; `math` and `np` (a numpy subset) are already available",
    ast.ImportFrom: "imports are not allowed; `math` and `np` (a numpy subset) are already available",
    ast.While: f"while loops are not allowed (they can run forever); use `for i in range(n)` with n <= {MAX_RANGE}",
    ast.Lambda: "lambda is not allowed; write the expression inline",
    ast.FunctionDef: "nested functions are not allowed; inline the helper into reward()",
    ast.AsyncFunctionDef: "async functions are not allowed; write a plain `def reward(state):`",
    ast.ClassDef: "classes are not allowed; reward code is one function",
    ast.Yield: "yield is not allowed: reward() must return (total, components), not a generator",
    ast.YieldFrom: "yield is not allowed: reward() must return (total, components), not a generator",
    ast.Await: "await is not allowed; reward code is synchronous",
    ast.Global: "global is not allowed; keep every value local to reward()",
    ast.Nonlocal: "nonlocal is not allowed; keep every value local to reward()",
    ast.Try: "try/except is not allowed; guard risky values with `if` (e.g. division by zero)",
    ast.Raise: "raise is not allowed; return a finite penalty instead",
    ast.Assert: "assert is not allowed; return a finite penalty instead",
    ast.With: "with is not allowed; there is nothing to open in reward code",
    ast.Delete: "del is not allowed; build a new dict instead",
    ast.JoinedStr: "f-strings are not allowed; use constant strings as component names",
    ast.NamedExpr: "the walrus operator := is not allowed; assign on its own line",
    ast.MatMult: "the @ operator is not allowed; reward code works on scalars",
    ast.LShift: "bit shifts are not allowed; multiply by a float instead",
    ast.RShift: "bit shifts are not allowed; divide by a float instead",
    ast.Invert: "the ~ operator is not allowed; use `not` for booleans",
}
for _name in ("TryStar", "Match", "AsyncFor", "AsyncWith"):
    if hasattr(ast, _name):
        _REFUSED_NODES[getattr(ast, _name)] = f"{_name} statements are not allowed in reward code"

_TOP_LEVEL_NAMES: dict[type[ast.AST], str] = {
    ast.If: "an `if` block (e.g. `if __name__ == '__main__':`)",
    ast.For: "a `for` loop",
    ast.While: "a `while` loop",
    ast.Expr: "an expression (e.g. a call)",
    ast.ClassDef: "a class",
    ast.AsyncFunctionDef: "an `async def` (AsyncFunctionDef)",
    ast.Try: "a `try` block",
    ast.With: "a `with` block",
    ast.Pass: "`pass`",
}
_GLOBALS: frozenset[str] = frozenset(SAFE_BUILTINS) | frozenset(MODULE_NAMES)
_MODULE_ATTRS: dict[str, frozenset[str]] = {"math": frozenset(MATH_NAMES), "np": frozenset(NP_NAMES)}


@dataclass
class ValidatedReward:
    """What the checker learnt about valid code: the function node and its parameter name."""

    tree: ast.Module
    function: ast.FunctionDef
    param: str


def parse_and_validate(code: str) -> ValidatedReward:
    """Parse `code` and check it against the allowlist; raise RewardCodeError listing every problem."""
    if not isinstance(code, str):
        raise RewardCodeError(f"reward code must be a str, got {type(code).__name__}")
    if len(code) > MAX_CODE_CHARS:
        raise RewardCodeError(
            f"reward code is {len(code)} characters, over the limit of {MAX_CODE_CHARS}; "
            "a reward function should fit on a screen"
        )
    if "\x00" in code:
        raise RewardCodeError("reward code contains a NUL byte; send plain text")
    try:
        tree = ast.parse(code, filename="<reward>", mode="exec")
    except SyntaxError as exc:
        raise RewardCodeError(f"syntax error: {exc.msg}; fix the Python syntax", exc.lineno) from None
    except RecursionError:
        raise RewardCodeError(
            "reward code is nested too deeply to parse; split long expressions into variables"
        ) from None
    except (ValueError, MemoryError) as exc:
        raise RewardCodeError(f"reward code cannot be parsed ({type(exc).__name__}); simplify it") from None

    function = _find_reward_function(tree)
    param = _check_signature(function)
    checker = _Checker(param)
    for stmt in function.body:
        checker.visit(stmt)
    checker.check_names()
    if not checker.saw_return:
        checker.problem(function, "reward() never returns; end with `return total, components`")
    if checker.problems:
        # By line; on one line a forbidden or unknown name (the root cause) before its attribute use.
        problems = sorted(checker.problems, key=lambda p: (p[0] or 0, p[1]))
        lineno, _, first = problems[0]
        rest = [f"line {ln}: {msg}" for ln, _, msg in problems[1:]]
        message = first if not rest else first + "\nalso:\n" + "\n".join(rest)
        raise RewardCodeError(message, lineno)
    return ValidatedReward(tree=tree, function=function, param=param)


def _find_reward_function(tree: ast.Module) -> ast.FunctionDef:
    functions: list[ast.FunctionDef] = []
    for i, stmt in enumerate(tree.body):
        if isinstance(stmt, ast.FunctionDef):
            functions.append(stmt)
        elif (
            i == 0
            and isinstance(stmt, ast.Expr)
            and isinstance(stmt.value, ast.Constant)
            and (isinstance(stmt.value.value, str))
        ):
            continue  # module docstring
        elif isinstance(stmt, ast.Import | ast.ImportFrom):
            raise RewardCodeError(_REFUSED_NODES[ast.Import], stmt.lineno)
        elif isinstance(stmt, ast.Assign | ast.AnnAssign | ast.AugAssign):
            raise RewardCodeError(
                "top-level assignments (globals) are not allowed; move the constant inside reward()",
                stmt.lineno,
            )
        else:
            what = _TOP_LEVEL_NAMES.get(type(stmt), f"a {type(stmt).__name__} statement")
            raise RewardCodeError(
                f"only `def reward(state):` may appear at the top level, found {what}; "
                "move the code inside reward() or delete it (tests and examples do not belong here)",
                stmt.lineno,
            )
    if not functions:
        raise RewardCodeError("no function found; define exactly one `def reward(state):`")
    names = [f.name for f in functions]
    if len(functions) > 1:
        raise RewardCodeError(
            f"exactly one top-level function `def reward(state):` is allowed, found {names}; "
            "inline the helpers into reward()",
            functions[1].lineno,
        )
    if names[0] != "reward":
        raise RewardCodeError(
            f"the function must be named `reward`, found `{names[0]}`; rename it",
            functions[0].lineno,
        )
    return functions[0]


def _check_signature(function: ast.FunctionDef) -> str:
    args = function.args
    if function.decorator_list:
        raise RewardCodeError("decorators are not allowed on reward()", function.lineno)
    extra = args.posonlyargs or args.vararg or args.kwonlyargs or args.kwarg
    if extra or len(args.args) != 1:
        raise RewardCodeError(
            "reward() takes exactly one parameter: `def reward(state):`, "
            f"found {len(args.args) + len(args.posonlyargs) + len(args.kwonlyargs)} parameters"
            + (" and *args/**kwargs" if args.vararg or args.kwarg else ""),
            function.lineno,
        )
    if args.defaults or args.kw_defaults:
        raise RewardCodeError("default argument values are not allowed in reward()", function.lineno)
    if hasattr(function, "type_params") and function.type_params:
        raise RewardCodeError("type parameters are not allowed on reward()", function.lineno)
    param = args.args[0].arg
    if param.startswith("_"):
        raise RewardCodeError("the parameter name must not start with '_'; use `state`", function.lineno)
    return param


class _Checker(ast.NodeVisitor):
    """Walks the body of reward() once, collecting every problem with its line."""

    def __init__(self, param: str) -> None:
        self.param = param
        self.problems: list[tuple[int | None, int, str]] = []
        self.assigned: set[str] = set()
        self.loaded: list[ast.Name] = []
        self.saw_return = False

    def problem(self, node: ast.AST, message: str, rank: int = 1) -> None:
        self.problems.append((getattr(node, "lineno", None), rank, message))

    def generic_visit(self, node: ast.AST) -> None:
        refused = _REFUSED_NODES.get(type(node))
        if refused is not None:
            self.problem(node, refused)
            return
        if not isinstance(node, _ALLOWED_NODES):
            self.problem(node, f"{type(node).__name__} is not allowed in reward code")
            return
        super().generic_visit(node)

    def visit_Return(self, node: ast.Return) -> None:
        self.saw_return = True
        value = node.value
        if value is None:
            self.problem(node, "bare `return`; return `total, components`")
        elif isinstance(value, ast.Tuple) and len(value.elts) != 2:
            self.problem(
                node,
                f"reward() returns a {len(value.elts)}-tuple; return exactly `total, components` "
                "(a float and a dict of named floats)",
            )
        elif isinstance(value, ast.Constant | ast.BinOp | ast.UnaryOp | ast.List | ast.Dict):
            self.problem(
                node,
                "reward() must return `total, components`: a float and a dict mapping component names to floats",
            )
        self.generic_visit(node)

    def visit_Constant(self, node: ast.Constant) -> None:
        if isinstance(node.value, bytes):
            self.problem(node, "bytes literals are not allowed; use str for component names")
        elif isinstance(node.value, complex):
            self.problem(node, "complex numbers are not allowed; rewards are real floats")
        elif node.value is Ellipsis:
            self.problem(node, "`...` is not allowed; write the missing code")

    def visit_Name(self, node: ast.Name) -> None:
        name = node.id
        if name.startswith("_"):
            self.problem(node, f"names starting with '_' are not allowed (`{name}`); rename it")
            return
        if isinstance(node.ctx, ast.Store):
            self._check_store(node, name)
        else:
            self.loaded.append(node)

    def _check_store(self, node: ast.AST, name: str) -> None:
        if name == self.param:
            self.problem(node, f"do not reassign the parameter `{name}`; use a new variable name")
        elif name in _GLOBALS or name == "reward" or name in FORBIDDEN_NAMES:
            self.problem(node, f"`{name}` shadows a built-in name; pick another variable name")
        else:
            self.assigned.add(name)

    def check_names(self) -> None:
        """Loads are checked after the walk, when every local assignment is known."""
        for node in self.loaded:
            name = node.id
            if name == self.param or name in self.assigned or name in _GLOBALS:
                continue
            if name == "reward":
                self.problem(node, "reward() must not refer to itself (recursion is not allowed)", rank=0)
            elif name in FORBIDDEN_NAMES:
                self.problem(node, f"`{name}` is not available: {FORBIDDEN_NAMES[name]}", rank=0)
            else:
                self.problem(
                    node,
                    f"name `{name}` is not defined; reward code can use `{self.param}.<field>`, "
                    f"local variables, math, np and the built-ins {', '.join(SAFE_BUILTINS[:-3])}",
                    rank=0,
                )

    def visit_Attribute(self, node: ast.Attribute) -> None:
        attr = node.attr
        if isinstance(node.ctx, ast.Store):
            self.problem(
                node,
                f"assigning attributes (`.{attr} = ...`) is not allowed; the state is read-only, use a local variable",
            )
            self.visit(node.value)
            return
        base = node.value
        if attr.startswith("_"):
            self.problem(
                node,
                f"attributes starting with '_' are not allowed (`.{attr}`); read the state as `{self.param}.<field>`",
            )
        elif isinstance(base, ast.Name) and base.id == self.param:
            if attr not in STATE_FIELDS:
                self.problem(
                    node, f"`{self.param}.{attr}` is not a state variable; available: {', '.join(sorted(STATE_FIELDS))}"
                )
        elif isinstance(base, ast.Name) and base.id in _MODULE_ATTRS:
            if attr not in _MODULE_ATTRS[base.id]:
                self.problem(
                    node, f"`{base.id}.{attr}` is not available; allowed: {', '.join(sorted(_MODULE_ATTRS[base.id]))}"
                )
        elif attr not in METHOD_NAMES and attr not in STATE_FIELDS:
            self.problem(
                node,
                f"attribute `.{attr}` is not allowed; reward code may read "
                f"`{self.param}.<field>`, math.*, np.* and the dict/list methods "
                f"{', '.join(sorted(METHOD_NAMES))}",
            )
        self.visit(base)

    def visit_BinOp(self, node: ast.BinOp) -> None:
        if isinstance(node.op, ast.Mod) and isinstance(node.left, ast.Constant) and isinstance(node.left.value, str):
            self.problem(node, "string formatting with % is not allowed; use constant strings")
            return
        self.generic_visit(node)

    def visit_AugAssign(self, node: ast.AugAssign) -> None:
        if isinstance(node.target, ast.Attribute):
            self.problem(node, "assigning attributes is not allowed; use a local variable")
            return
        if isinstance(node.target, ast.Subscript) and not _simple_key(node.target.slice):
            self.problem(node, "`x[key] += ...` needs a constant or variable key; write `x[key] = x[key] + ...`")
        self.generic_visit(node)

    def visit_Call(self, node: ast.Call) -> None:
        for kw in node.keywords:
            if kw.arg is None:
                self.problem(node, "`**kwargs` in calls is not allowed; pass keywords explicitly")
        for arg in node.args:  # `f(*args)` is the one place a star may appear
            if isinstance(arg, ast.Starred):
                self.visit(arg.value)
            else:
                self.visit(arg)
        self.visit(node.func)
        for kw in node.keywords:
            self.visit(kw.value)

    def visit_Starred(self, node: ast.Starred) -> None:
        if isinstance(node.ctx, ast.Store):
            self.problem(node, "starred assignment (`a, *b = ...`) is not allowed; index explicitly")
        else:
            self.problem(node, "`*` unpacking inside a list, tuple or set is not allowed; build it explicitly")

    def visit_Subscript(self, node: ast.Subscript) -> None:
        if isinstance(node.ctx, ast.Store) and _has_slice(node.slice):
            self.problem(node, "slice assignment (`x[a:b] = ...`) is not allowed; build a new list instead")
            return
        self.generic_visit(node)

    def visit_Dict(self, node: ast.Dict) -> None:
        if any(key is None for key in node.keys):
            self.problem(node, "`**` unpacking inside a dict is not allowed; copy entries explicitly")
            return
        self.generic_visit(node)

    def visit_comprehension(self, node: ast.comprehension) -> None:
        if node.is_async:
            self.problem(node.target, "async comprehensions are not allowed")
            return
        self.generic_visit(node)

    def visit_AnnAssign(self, node: ast.AnnAssign) -> None:
        if node.value is None:
            self.problem(node, "annotation without a value; write `name = value`")
            return
        self.visit(node.target)
        self.visit(node.value)  # the annotation itself is dropped before compiling


def _has_slice(node: ast.AST) -> bool:
    return isinstance(node, ast.Slice) or (
        isinstance(node, ast.Tuple) and any(isinstance(e, ast.Slice) for e in node.elts)
    )


def _simple_key(node: ast.AST) -> bool:
    return isinstance(node, ast.Constant | ast.Name)
