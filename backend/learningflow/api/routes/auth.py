"""Sign in and out (login page, session cookies), the current user, one's own password and API tokens."""

from __future__ import annotations

from fastapi import APIRouter, Form, Request
from fastapi.responses import HTMLResponse, JSONResponse, RedirectResponse, Response
from sqlmodel import select

from learningflow.api.auth import SESSION_COOKIE, clear_login_cookies, set_login_cookies
from learningflow.api.deps import PrincipalDep, SessionDep
from learningflow.api.templating import templates
from learningflow.auth import service
from learningflow.auth.passwords import MAX_LENGTH
from learningflow.auth.ratelimit import LoginLimiter
from learningflow.auth.settings import get_auth_settings
from learningflow.runs import NotFound
from learningflow.schemas import Me, PasswordChange, TokenCreate, TokenCreated, TokenRevoked, TokenView
from learningflow.store.models import ApiToken, User

router = APIRouter(tags=["auth"])

_settings = get_auth_settings()
limiter = LoginLimiter(_settings.login_failures, _settings.login_window_s, _settings.login_failures_per_account)


def _safe_next(target: str) -> str:
    """Only a local path: never redirect a fresh login to another site."""
    return target if target.startswith("/") and not target.startswith(("//", "/\\")) else "/"


def _login_page(request: Request, next_url: str, error: str = "", status: int = 200, username: str = ""):
    return templates.TemplateResponse(
        request, "login.html", {"next": next_url, "error": error, "username": username}, status_code=status
    )


@router.get("/login", response_class=HTMLResponse, include_in_schema=False)
def login_page(request: Request, next: str = "/"):
    return _login_page(request, _safe_next(next))


@router.post("/login", response_class=HTMLResponse, include_in_schema=False)
def login(
    request: Request,
    session: SessionDep,
    username: str = Form("", max_length=64),
    password: str = Form("", max_length=MAX_LENGTH),
    next: str = Form("/", max_length=2000),
):
    client = request.client.host if request.client else "?"
    next_url = _safe_next(next)
    wait = limiter.retry_after(client, username)
    if wait > 0:
        response = _login_page(request, next_url, f"too many failed logins; try again in {wait:.0f} s", 429, username)
        response.headers["Retry-After"] = str(int(wait) + 1)
        return response
    user = service.authenticate(session, username, password)
    if user is None:
        limiter.failed(client, username)
        return _login_page(request, next_url, "wrong username or password", 401, username)
    limiter.succeeded(client, username)
    token = service.open_session(session, user)
    session.commit()
    response = RedirectResponse(next_url, status_code=303)
    set_login_cookies(response, request, token)
    return response


@router.post("/logout", include_in_schema=False)
def logout(request: Request, session: SessionDep) -> Response:
    cookie = request.cookies.get(SESSION_COOKIE)
    if cookie:
        service.close_session(session, cookie)
        session.commit()
    response = RedirectResponse("/login", status_code=303)
    clear_login_cookies(response)
    return response


@router.get("/api/auth/me", response_model=Me)
def me(principal: PrincipalDep) -> dict:
    return {"username": principal.username, "role": principal.role, "via": principal.via}


def _token_view(row: ApiToken) -> dict:
    return {"id": row.id, "name": row.name, "created_at": row.created_at, "last_used_at": row.last_used_at}


@router.post("/api/auth/password", response_model=Me)
def change_password(body: PasswordChange, request: Request, principal: PrincipalDep, session: SessionDep) -> Response:
    """Change your own password (the current one required); every other browser is signed out, this one stays."""
    user = session.get(User, principal.user_id)
    try:
        service.change_own_password(session, user, body.current_password, body.new_password)
    except service.AccountError as exc:
        field, _, message = str(exc).partition(": ")
        error = {"loc": ["body", field], "msg": message or str(exc), "type": "value_error"}
        return JSONResponse({"detail": [error]}, status_code=422)
    token = service.open_session(session, user) if principal.via == "session" else ""
    session.commit()
    response = JSONResponse({"username": user.username, "role": user.role, "via": principal.via})
    if token:
        set_login_cookies(response, request, token)
    return response


@router.get("/api/auth/tokens", response_model=list[TokenView])
def list_tokens(principal: PrincipalDep, session: SessionDep) -> list[dict]:
    rows = session.exec(
        select(ApiToken).where(ApiToken.user_id == principal.user_id, ApiToken.revoked == False)  # noqa: E712
    ).all()
    return [_token_view(r) for r in rows]


@router.post("/api/auth/tokens", status_code=201, response_model=TokenCreated)
def create_token(body: TokenCreate, principal: PrincipalDep, session: SessionDep) -> dict:
    """A new API token for the caller; the value is shown in this response only."""
    user = session.get(User, principal.user_id)
    row, plain = service.create_token(session, user, body.name)
    session.commit()
    return {**_token_view(row), "token": plain}


@router.delete("/api/auth/tokens/{token_id}", response_model=TokenRevoked)
def revoke_token(token_id: int, principal: PrincipalDep, session: SessionDep) -> dict:
    row = session.get(ApiToken, token_id)
    if row is None or row.user_id != principal.user_id or row.revoked:
        raise NotFound(f"token {token_id} does not exist")
    row.revoked = True
    session.add(row)
    session.commit()
    return {"id": token_id, "revoked": True}
