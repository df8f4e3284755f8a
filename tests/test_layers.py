"""The package's floors: every import (function-local ones included) points down the layer order, and no two
modules import each other, directly or round a circle. Read from the source with `ast`, nothing is imported."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = {
    "learningflow": ROOT / "backend" / "learningflow",
    "learningflow_worker": ROOT / "worker" / "learningflow_worker",
}

# The floors from the bottom up (as in DESIGN.md); a room may import its own floor's room and any room below.
# `learningflow` is the package root (its __version__); the worker is an entry point beside api and cli.
LAYERS: list[set[str]] = [
    {"learningflow", "settings", "redact"},
    {"sim"},
    {"reward"},
    {"rl"},
    {"agents"},
    {"store"},
    {"schemas"},
    {"events", "leases", "auth"},
    {"runs"},
    {"evaluations"},
    {"queue"},
    {"experiments"},
    {"reports"},
    {"api"},
    {"cli", "learningflow_worker"},
]
FLOOR = {room: level for level, rooms in enumerate(LAYERS) for room in rooms}


def module_name(path: Path) -> str:
    for package, folder in PACKAGES.items():
        if path.is_relative_to(folder):
            parts = [package, *path.relative_to(folder).with_suffix("").parts]
            return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
    raise ValueError(path)


def all_modules() -> dict[str, Path]:
    return {module_name(p): p for folder in PACKAGES.values() for p in folder.rglob("*.py")}


def imports_of(path: Path, modules: dict[str, Path]) -> set[str]:
    """The project modules `path` imports anywhere in its body: `from a.b import c` names a.b.c when c is a
    module, else a.b."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            for alias in node.names:
                full = f"{node.module}.{alias.name}"
                found.add(full if full in modules else node.module)
    return {name for name in found if name in modules}


def room(module: str) -> str:
    parts = module.split(".")
    if parts[0] == "learningflow_worker":
        return "learningflow_worker"
    return parts[1] if len(parts) > 1 else "learningflow"


def graph() -> dict[str, set[str]]:
    modules = all_modules()
    return {name: imports_of(path, modules) - {name} for name, path in modules.items()}


def test_every_room_has_a_floor():
    assert {room(m) for m in all_modules()} <= set(FLOOR), "add the new package to LAYERS (and DESIGN.md)"


def test_no_import_runs_back_up():
    upward = sorted(
        f"{source} imports {target} ({room(source)} is below {room(target)})"
        for source, targets in graph().items()
        for target in targets
        if FLOOR[room(target)] > FLOOR[room(source)]
    )
    assert upward == []


def test_no_import_circles():
    edges = graph()
    state: dict[str, int] = {}  # 1 = on the current path, 2 = done
    circles: list[list[str]] = []

    def visit(node: str, path: list[str]) -> None:
        state[node] = 1
        for target in sorted(edges[node]):
            if state.get(target) == 1:
                circles.append(path[path.index(target) :] + [target])
            elif target not in state:
                visit(target, [*path, target])
        state[node] = 2

    for start in sorted(edges):
        if start not in state:
            visit(start, [start])
    assert [" -> ".join(c) for c in circles] == []


def test_the_checker_sees_local_imports(tmp_path):
    """A function-local import counts as much as one at the top (they used to hide arrows)."""
    source = tmp_path / "m.py"
    source.write_text("def f():\n    from learningflow.runs import plan\n    import learningflow.sim\n")
    assert imports_of(source, {"learningflow.runs": source, "learningflow.sim": source}) == {
        "learningflow.runs",
        "learningflow.sim",
    }
