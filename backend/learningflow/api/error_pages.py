"""Errors of page routes as pages: a browser navigating to /runs/999 or /compare?runs=x gets a readable page
with what to fix (404, 403, 409, 422, 503), never raw JSON; the JSON routes under /api keep answering JSON."""

from __future__ import annotations

from fastapi import Request
from fastapi.responses import Response

from learningflow.api.templating import templates

TITLES = {
    400: "Bad request",
    403: "Not allowed",
    404: "Not found",
    409: "Not possible now",
    413: "Too large",
    422: "Cannot use that address",
    503: "Unavailable for a moment",
}
HINTS = {
    403: "Ask an admin to change your role if you need this page.",
    404: "It may have been deleted, or the address is mistyped.",
    422: "Fix the address (the part named above) and try again.",
    503: "Nothing was changed; reload in a few seconds.",
}


def wants_page(request: Request) -> bool:
    """A browser navigating to a page (GET outside /api, asking for HTML), not a script asking for JSON."""
    return (
        request.method == "GET"
        and not request.url.path.startswith("/api/")
        and "text/html" in request.headers.get("accept", "")
    )


def error_page(request: Request, status: int, details: list[str]) -> Response:
    context = {
        "status": status,
        "title": TITLES.get(status, "Something went wrong"),
        "details": details,
        "hint": HINTS.get(status, ""),
    }
    return templates.TemplateResponse(request, "error.html", context, status_code=status)


def validation_lines(errors: list[dict]) -> list[str]:
    """A 422's field errors as sentences naming the part of the address: "runs: Input should be ..."."""
    lines = []
    for e in errors:
        where = ".".join(
            str(p) for p in e.get("loc", ()) if p not in ("query", "path", "body") and not isinstance(p, int)
        )
        message = str(e.get("msg", "")).removeprefix("Value error, ")
        lines.append(f"{where}: {message}" if where else message)
    return lines
