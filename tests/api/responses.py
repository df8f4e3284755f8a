"""Compare what a route returns (its endpoint called directly, before the response model) with what the
client receives (after it): a response model that drops or changes a value shows up as a difference."""

from __future__ import annotations

import json
from typing import Any

from fastapi.routing import iter_route_contexts
from pydantic import TypeAdapter

_ANY = TypeAdapter(Any)


def endpoint(app, method: str, path: str):
    """The endpoint function of `method path` (a path template, e.g. /api/runs/{run_id})."""
    for route in iter_route_contexts(app.routes):
        if route.path_format == path and method in (route.methods or ()):
            return route.endpoint
    raise LookupError(f"no route {method} {path}")


def as_sent_before(raw) -> Any:
    """`raw` as the routes sent it before they had response models (`-> dict`: pydantic's JSON dump)."""
    return json.loads(_ANY.dump_json(raw))


def differences(before, after, where: str = "body") -> list[str]:
    """Every lost, added or changed value (an int that became a float counts: the bodies must be the same)."""
    if isinstance(before, dict) and isinstance(after, dict):
        found = [f"{where}.{key}: lost" for key in before.keys() - after.keys()]
        found += [f"{where}.{key}: added" for key in after.keys() - before.keys()]
        for key in before.keys() & after.keys():
            found += differences(before[key], after[key], f"{where}.{key}")
        return found
    if isinstance(before, list) and isinstance(after, list):
        if len(before) != len(after):
            return [f"{where}: {len(before)} items became {len(after)}"]
        return [
            p for i, (b, a) in enumerate(zip(before, after, strict=True)) for p in differences(b, a, f"{where}[{i}]")
        ]
    if type(before) is not type(after) or before != after:
        return [f"{where}: {before!r} became {after!r}"]
    return []
