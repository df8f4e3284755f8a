"""The OpenAPI schema documents what the JSON API takes and returns: every JSON route under /api has a response
model with properties, every request body is a model of `learningflow.schemas`, and no route file defines its
own payload models. Read in-process from `create_app().openapi()` (what routes.docs serves at /openapi.json)."""

from __future__ import annotations

import inspect
import typing

import pytest
from fastapi.routing import APIRoute, iter_route_contexts
from learningflow import schemas
from learningflow.api.app import create_app
from learningflow.api.routes import (
    admin_pages,
    auth,
    docs,
    evaluations,
    events,
    experiment_pages,
    experiments,
    pages,
    proposals,
    reports,
    review,
    users,
)
from learningflow.api.routes import runs as runs_routes
from pydantic import BaseModel
from sse_starlette.sse import EventSourceResponse

ROUTE_MODULES = (
    admin_pages,
    auth,
    docs,
    evaluations,
    events,
    experiment_pages,
    experiments,
    pages,
    proposals,
    reports,
    review,
    runs_routes,
    users,
)
STREAMS = {("GET", "/api/runs/{run_id}/events"), ("GET", "/api/experiments/{experiment_id}/events")}  # SSE, not JSON


@pytest.fixture(scope="module")
def app():
    return create_app()


@pytest.fixture(scope="module")
def spec(app) -> dict:
    return app.openapi()


def json_routes(app) -> list[tuple[str, str, object]]:
    """(method, path, route) of every JSON route under /api (and /health) in the schema; `route` is the
    route as included (full path, the router's settings applied), `route.original_route` the APIRoute."""
    found = []
    for route in iter_route_contexts(app.routes):  # included routers flattened
        if not isinstance(route.original_route, APIRoute) or not route.include_in_schema:
            continue
        if not (route.path_format.startswith("/api/") or route.path_format == "/health"):
            continue
        for method in sorted(route.methods - {"HEAD"}):
            if (method, route.path_format) in STREAMS:
                assert issubclass(route.original_route.response_class, EventSourceResponse), route.path_format
                continue
            found.append((method, route.path_format, route))
    return found


def resolve(spec: dict, schema: dict) -> dict:
    while "$ref" in schema:
        schema = spec["components"]["schemas"][schema["$ref"].rsplit("/", 1)[-1]]
    return schema


def has_properties(spec: dict, schema: dict) -> bool:
    """An object schema with properties, or an array of them (an empty `{}` or a bare `object` is not)."""
    schema = resolve(spec, schema)
    if schema.get("type") == "array":
        return has_properties(spec, schema.get("items", {}))
    return schema.get("type") == "object" and bool(schema.get("properties"))


def models_in(annotation) -> list[type]:
    """The classes inside a response_model annotation: RunView, list[RunView] -> [RunView]."""
    if isinstance(annotation, type) and typing.get_origin(annotation) is None:
        return [annotation]
    return [m for arg in typing.get_args(annotation) for m in models_in(arg)]


def test_the_json_routes_are_found(app):
    paths = {(m, p) for m, p, _ in json_routes(app)}
    assert ("GET", "/api/runs/{run_id}") in paths and ("POST", "/api/users") in paths
    assert len(paths) >= 30


def test_every_json_route_documents_a_response_with_properties(app, spec):
    problems = []
    for method, path, route in json_routes(app):
        responses = spec["paths"][path][method.lower()]["responses"]
        success = [code for code in responses if code in {"200", "201", "202"}]
        if success != [str(route.status_code or 200)]:
            problems.append(f"{method} {path}: documented success codes {success}, answers {route.status_code}")
            continue
        schema = responses[success[0]].get("content", {}).get("application/json", {}).get("schema", {})
        if not has_properties(spec, schema):
            problems.append(f"{method} {path}: response schema without properties: {schema}")
    assert problems == []


RESPONSE_MODULES = ("learningflow.schemas.responses", "learningflow.schemas.experiment_responses")


def test_response_models_are_the_public_schemas(app):
    problems = []
    for method, path, route in json_routes(app):
        found = models_in(route.response_model)
        if not found or not all(issubclass(m, BaseModel) for m in found):
            problems.append(f"{method} {path}: response_model {route.response_model!r}")
        elif any(m.__module__ not in RESPONSE_MODULES for m in found):
            problems.append(f"{method} {path}: {found} not from {' or '.join(RESPONSE_MODULES)}")
        elif any(getattr(schemas, m.__name__, None) is not m for m in found):
            problems.append(f"{method} {path}: {found} not exported by learningflow.schemas")
    assert problems == []


def test_request_bodies_are_the_schemas_models(app, spec):
    public = {m.__name__: m for m in schemas.REQUEST_MODELS}
    problems, seen = [], set()
    for method, path, route in json_routes(app):
        body = spec["paths"][path][method.lower()].get("requestBody")
        params = route.original_route.dependant.body_params
        if body is None:
            if params:
                problems.append(f"{method} {path}: a body parameter the schema does not document")
            continue
        ref = body["content"]["application/json"]["schema"].get("$ref", "")
        name = ref.rsplit("/", 1)[-1]
        if name not in public:
            problems.append(f"{method} {path}: request body {ref or body} is not a learningflow.schemas model")
        elif [p.field_info.annotation for p in params] != [public[name]]:
            problems.append(f"{method} {path}: the route's body is not learningflow.schemas.{name}")
        seen.add(name)
    assert problems == []
    assert seen == set(public)  # every request model is some route's body


def test_route_files_define_no_payload_models():
    defined = [
        f"{module.__name__}.{name}"
        for module in ROUTE_MODULES
        for name, obj in vars(module).items()
        if inspect.isclass(obj) and issubclass(obj, BaseModel) and obj.__module__ == module.__name__
    ]
    assert defined == []


def test_request_models_reject_unknown_keys():
    assert all(m.model_config.get("extra") == "forbid" for m in (*schemas.REQUEST_MODELS, *schemas.PARTS))


def test_password_limits_match_the_account_rules():
    from learningflow.auth import passwords

    assert (schemas.PASSWORD_MIN_LENGTH, schemas.PASSWORD_MAX_LENGTH) == (passwords.MIN_LENGTH, passwords.MAX_LENGTH)
    password = schemas.UserCreate.model_json_schema()["properties"]["password"]
    assert (password["minLength"], password["maxLength"]) == (passwords.MIN_LENGTH, passwords.MAX_LENGTH)


def test_no_response_claims_rfc3339_times(spec):
    """Stored times carry no UTC offset, so a `format: date-time` would fail every validating client."""

    def formats(node):
        if isinstance(node, dict):
            yield node.get("format")
            for value in node.values():
                yield from formats(value)
        elif isinstance(node, list):
            for value in node:
                yield from formats(value)

    names = {
        name
        for name, obj in vars(schemas.responses).items()
        if inspect.isclass(obj)
        and issubclass(obj, BaseModel)
        and obj.__module__ == schemas.responses.__name__
        and not name.startswith("_")  # shared bases are not schemas of their own
    }
    response_schemas = {name: schema for name, schema in spec["components"]["schemas"].items() if name in names}
    assert len(response_schemas) == len(names) and "date-time" not in set(formats(response_schemas))
