"""The names of a reward program's components, read from its source (no run needed): the string keys of the
dict literals it builds and of the `name[...] = ` subscripts it assigns, in order of appearance."""

from __future__ import annotations

import ast


def component_names(code: str) -> list[str]:
    """Component names a reward program returns (best effort: code that does not parse has none)."""
    try:
        tree = ast.parse(code)
    except (SyntaxError, ValueError):
        return []
    names: dict[str, None] = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.Dict):
            keys = [k.value for k in node.keys if isinstance(k, ast.Constant) and isinstance(k.value, str)]
            if keys and len(keys) == len(node.keys):  # a dict of named terms, not a lookup table
                names.update(dict.fromkeys(keys))
        elif isinstance(node, ast.Assign):
            for target in node.targets:
                if isinstance(target, ast.Subscript) and isinstance(key := target.slice, ast.Constant):
                    if isinstance(key.value, str):
                        names[key.value] = None
    return list(names)
