"""Property-based requests from the app's own OpenAPI schema (schemathesis), over real HTTP against a live
server: no 500 anywhere, and every documented response matches its schema. Bounded: a few examples per
operation; the server runs without a worker, so created runs only wait."""

from __future__ import annotations

import schemathesis
from hypothesis import HealthCheck, given, settings
from schemathesis.checks import not_a_server_error
from schemathesis.specs.openapi.checks import (
    content_type_conformance,
    response_headers_conformance,
    response_schema_conformance,
)

from tests.support.stack import running_stack

CHECKS = [not_a_server_error, response_schema_conformance, content_type_conformance, response_headers_conformance]
EXAMPLES = 12  # per operation: the whole run stays well under two minutes


def _fuzz(operation, headers: dict) -> str | None:
    @given(case=operation.as_strategy())
    @settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=list(HealthCheck), database=None)
    def run(case):
        case.call_and_validate(headers=headers, checks=CHECKS, timeout=10)

    try:
        run()
    except (Exception, BaseExceptionGroup) as exc:  # schemathesis: a failure group with a curl line
        return f"{operation.label}: {exc}"
    return None


def test_api_conforms_to_its_schema(tmp_path):
    with running_stack(tmp_path / "fuzz", worker=False) as stack:
        stack.http.post("/api/runs", json={"name": "seed run", "total_episodes": 2, "stage_episodes": 2})
        schema = schemathesis.openapi.from_url(stack.base_url + "/openapi.json", headers=stack.auth_headers)
        schema = schema.exclude(method="DELETE", path_regex="^/api/auth/tokens")  # would revoke our own token
        operations = [result.ok() for result in schema.get_all_operations()]
        assert len(operations) >= 10
        failures = [f for op in operations if (f := _fuzz(op, stack.auth_headers))]
        assert stack.http.get("/health").status_code == 200
    assert failures == [], "\n\n".join(failures)
