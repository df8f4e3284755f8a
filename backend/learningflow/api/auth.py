"""Web side of accounts: who is calling (session cookie or bearer token), the role check on every route,
CSRF on every state-changing browser request, and clear errors (401 / 403 / 413 / 503)."""

from __future__ import annotations

import logging
from urllib.parse import quote, urlsplit

from fastapi import FastAPI, HTTPException, Request
from fastapi.responses import JSONResponse, RedirectResponse, Response
from sqlalchemy.exc import DataError, OperationalError
from sqlmodel import Session
from starlette.concurrency import run_in_threadpool
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from learningflow.api.error_pages import error_page, wants_page
from learningflow.auth import policy, service
from learningflow.auth.settings import get_auth_settings
from learningflow.store.db import get_engine

log = logging.getLogger(__name__)

SESSION_COOKIE = "lf_session"
CSRF_COOKIE = "lf_csrf"
CSRF_HEADER = "x-csrf-token"
CSRF_FIELD = "csrf_token"
MAX_BODY_BYTES = 1_000_000  # the largest request body accepted (reward code is far smaller)


class NotAuthenticated(Exception):
    """No valid session or token."""


class Forbidden(Exception):
    """Signed in, but not allowed (role too low, or CSRF / origin check failed)."""


class MustChangePassword(Exception):
    """An admin reset the password: the account must choose a new one before anything else."""


def _bearer(request: Request) -> str:
    scheme, _, value = request.headers.get("authorization", "").partition(" ")
    return value.strip() if scheme.lower() == "bearer" else ""


def _resolve(request: Request) -> service.Principal | None:
    token, cookie = _bearer(request), request.cookies.get(SESSION_COOKIE, "")
    if not token and not cookie:
        return None
    session = Session(get_engine())
    try:
        if token:
            return service.resolve_token(session, token)
        return service.resolve_session(session, cookie)
    finally:
        try:
            session.close()
        except OperationalError:  # the database dropped the connection: discard it
            session.invalidate()


def _same_origin(request: Request) -> bool:
    """No Origin (not a browser, or same-origin GET) or the Origin is this host (as the proxy forwarded it)."""
    origin = request.headers.get("origin")
    hosts = {request.headers.get("host", ""), request.headers.get("x-forwarded-host", "")} - {""}
    return origin is None or urlsplit(origin).netloc in hosts


async def _check_csrf(request: Request, principal: service.Principal) -> None:
    presented = request.headers.get(CSRF_HEADER, "")
    if not presented and request.headers.get("content-type", "").startswith(
        ("application/x-www-form-urlencoded", "multipart/form-data")
    ):
        presented = str((await request.form()).get(CSRF_FIELD, ""))
    if not service.csrf_matches(principal.session_token, presented):
        raise Forbidden("CSRF check failed: reload the page and try again (send the X-CSRF-Token header)")


async def authorize(request: Request) -> None:
    """App-wide dependency: every route is checked against `auth.policy` before it runs."""
    needed = policy.required_role(request.method, request.scope["path"])  # the path the router matched
    principal = await run_in_threadpool(_resolve, request)
    request.state.user = principal
    if request.method not in policy.SAFE_METHODS and not _same_origin(request):
        raise Forbidden("cross-origin request refused")
    if needed is None:
        return
    if principal is None:
        raise NotAuthenticated()
    if request.method not in policy.SAFE_METHODS and principal.via == "session":
        await _check_csrf(request, principal)
    if principal.must_change_password and request.scope["path"] not in policy.CHANGE_PASSWORD_PATHS:
        raise MustChangePassword()
    if not policy.allows(principal.role, needed):
        raise Forbidden(f"this needs the {needed} role; {principal.username} is {principal.role}")


def cookie_secure(request: Request) -> bool:
    configured = get_auth_settings().cookie_secure
    return request.url.scheme == "https" if configured is None else configured


def set_login_cookies(response: Response, request: Request, session_token: str) -> None:
    secure, max_age = cookie_secure(request), int(get_auth_settings().session_hours * 3600)
    response.set_cookie(
        SESSION_COOKIE, session_token, max_age=max_age, httponly=True, samesite="lax", secure=secure, path="/"
    )
    # Readable by the page's JS, which echoes it in X-CSRF-Token (double submit, bound to the session by HMAC).
    response.set_cookie(
        CSRF_COOKIE,
        service.csrf_token(session_token),
        max_age=max_age,
        httponly=False,
        samesite="strict",
        secure=secure,
        path="/",
    )


def clear_login_cookies(response: Response) -> None:
    response.delete_cookie(SESSION_COOKIE, path="/")
    response.delete_cookie(CSRF_COOKIE, path="/")


class BodyLimit:
    """Refuse request bodies over `limit` bytes with a 413 before any route reads them."""

    def __init__(self, app: ASGIApp, limit: int = MAX_BODY_BYTES):
        self.app, self.limit = app, limit

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        declared = dict(scope["headers"]).get(b"content-length")
        if declared is not None and declared.isdigit() and int(declared) > self.limit:
            return await self._too_large(scope, receive, send)
        seen = 0

        async def limited() -> Message:
            nonlocal seen
            message = await receive()
            seen += len(message.get("body", b""))
            if seen > self.limit:  # a chunked body has no length to check up front
                raise _TooLarge(self.limit)
            return message

        try:
            await self.app(scope, limited, send)
        except _TooLarge:  # raised outside a route (a route's body parsing answers it as an HTTPException)
            await self._too_large(scope, receive, send)

    async def _too_large(self, scope: Scope, receive: Receive, send: Send) -> None:
        await JSONResponse({"detail": _TooLarge(self.limit).detail}, status_code=413)(scope, receive, send)


class _TooLarge(HTTPException):
    """An HTTPException, so FastAPI's body parsing passes it on as a 413 instead of 'error parsing the body'."""

    def __init__(self, limit: int):
        super().__init__(status_code=413, detail=f"request body is larger than {limit} bytes; send less")


def install(app: FastAPI) -> None:
    """Register the error handlers and the body limit (the `authorize` dependency is set in create_app)."""

    @app.exception_handler(NotAuthenticated)
    async def _anonymous(request: Request, _exc: NotAuthenticated) -> Response:
        if request.method == "GET" and not request.url.path.startswith("/api/"):
            target = request.url.path + (f"?{request.url.query}" if request.url.query else "")
            return RedirectResponse(f"/login?next={quote(target, safe='')}", status_code=303)
        return JSONResponse(
            {"detail": "sign in first: log in, or send an API token as 'Authorization: Bearer <token>'"},
            status_code=401,
            headers={"WWW-Authenticate": "Bearer"},
        )

    @app.exception_handler(Forbidden)
    async def _forbidden(request: Request, exc: Forbidden) -> Response:
        if wants_page(request):
            return error_page(request, 403, [f"{exc}."])
        return JSONResponse({"detail": str(exc)}, status_code=403)

    @app.exception_handler(MustChangePassword)
    async def _must_change(request: Request, _exc: MustChangePassword) -> Response:
        if request.method == "GET" and not request.url.path.startswith("/api/"):
            return RedirectResponse("/account?must_change=1#password", status_code=303)
        detail = "an admin reset your password: choose a new one first (/account, or POST /api/auth/password)"
        return JSONResponse({"detail": detail}, status_code=403)

    @app.exception_handler(OperationalError)
    async def _db_down(request: Request, exc: OperationalError) -> Response:
        log.warning("database unavailable: %s", exc.orig)
        if wants_page(request):
            return error_page(request, 503, ["The database is unavailable right now."])
        return JSONResponse(
            {"detail": "the database is unavailable right now; nothing was changed, try again shortly"},
            status_code=503,
            headers={"Retry-After": "5"},
        )

    @app.exception_handler(OverflowError)
    @app.exception_handler(DataError)
    async def _out_of_range(_request: Request, exc: Exception) -> Response:
        # e.g. an id in the path beyond the database's integers; shaped like FastAPI's own 422s
        if "NUL" in str(getattr(exc, "orig", exc)):
            message = "text in the request holds a NUL character (\\u0000), which the database cannot store"
        else:
            message = "a number in the request is out of range for the database (ids and counts: at most 2147483647)"
        return JSONResponse({"detail": [{"loc": ["request"], "msg": message, "type": "value_error"}]}, status_code=422)

    app.add_middleware(BodyLimit)
