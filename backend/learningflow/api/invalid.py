"""The 422 answer to a request that fails validation, safe to render whatever the request held.

FastAPI's own handler echoes each failing input; an input of NaN, Infinity, 1e400 (a float overflow) or a
lone surrogate cannot be written as strict JSON, and the handler itself failed with a 500."""

from __future__ import annotations

import math

from fastapi import Request
from fastapi.encoders import jsonable_encoder
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse, Response

from learningflow.api.error_pages import error_page, validation_lines, wants_page


def json_safe(value: object) -> object:
    """`value` with non-finite numbers as their names ("nan", "inf") and unencodable text escaped."""
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    if isinstance(value, str):
        return value.encode("utf-8", "backslashreplace").decode("utf-8")
    if isinstance(value, dict):
        return {json_safe(k): json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [json_safe(v) for v in value]
    return value


async def invalid_request(request: Request, exc: RequestValidationError) -> Response:
    detail = json_safe(jsonable_encoder(exc.errors()))
    if wants_page(request):  # e.g. /compare?runs=x typed in the address bar
        return error_page(request, 422, validation_lines(detail))
    return JSONResponse(status_code=422, content={"detail": detail})
