"""Typed dependencies shared by the routes."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Annotated

from fastapi import Depends, Request
from sqlalchemy.exc import OperationalError
from sqlmodel import Session

from learningflow.api.auth import NotAuthenticated
from learningflow.auth.service import Principal
from learningflow.queue import CeleryDispatcher
from learningflow.runs import Dispatcher
from learningflow.store.db import get_engine


def get_session() -> Iterator[Session]:
    session = Session(get_engine())
    try:
        yield session
    finally:
        close_quietly(session)


def close_quietly(session: Session) -> None:
    """Close after the response; a connection the database dropped is discarded, not an error then."""
    try:
        session.close()
    except OperationalError:
        session.invalidate()


def get_dispatcher() -> Dispatcher:
    return CeleryDispatcher()


def get_principal(request: Request) -> Principal:
    """The signed-in caller, as resolved by `api.auth.authorize` for this request."""
    principal = getattr(request.state, "user", None)
    if principal is None:
        raise NotAuthenticated()
    return principal


def get_actor(principal: Annotated[Principal, Depends(get_principal)]) -> str:
    """Who decides: the signed-in user's name, recorded on every decision."""
    return principal.username


SessionDep = Annotated[Session, Depends(get_session)]
DispatcherDep = Annotated[Dispatcher, Depends(get_dispatcher)]
ActorDep = Annotated[str, Depends(get_actor)]
PrincipalDep = Annotated[Principal, Depends(get_principal)]
