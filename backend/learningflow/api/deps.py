"""Typed dependencies shared by the routes."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Annotated

from fastapi import Depends
from sqlmodel import Session

from learningflow.store.db import get_engine
from learningflow.workflow import Dispatcher


def get_session() -> Iterator[Session]:
    with Session(get_engine()) as session:
        yield session


def get_dispatcher() -> Dispatcher:
    from learningflow_worker.dispatch import CeleryDispatcher

    return CeleryDispatcher()


def get_actor() -> str:
    """Who decides; a fixed local reviewer until accounts exist."""
    return "local reviewer"


SessionDep = Annotated[Session, Depends(get_session)]
DispatcherDep = Annotated[Dispatcher, Depends(get_dispatcher)]
ActorDep = Annotated[str, Depends(get_actor)]
