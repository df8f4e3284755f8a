"""Admin only: list, create and change accounts (role, disabled, password)."""

from __future__ import annotations

from fastapi import APIRouter
from sqlmodel import select

from learningflow import runs
from learningflow.api.deps import PrincipalDep, SessionDep
from learningflow.auth import service
from learningflow.runs import Conflict, WorkflowError
from learningflow.schemas import UserCreate, UserUpdate, UserView
from learningflow.store.models import Role, User

router = APIRouter(prefix="/api/users", tags=["users"])


def user_view(user: User) -> dict:
    return {
        "id": user.id,
        "username": user.username,
        "role": user.role,
        "disabled": user.disabled,
        "must_change_password": user.must_change_password,
    }


@router.get("", response_model=list[UserView])
def list_users(session: SessionDep) -> list[dict]:
    return [user_view(u) for u in session.exec(select(User).order_by(User.id)).all()]


@router.post("", status_code=201, response_model=UserView)
def create_user(body: UserCreate, session: SessionDep) -> dict:
    try:
        user = service.create_user(session, body.username, body.password, body.role)
    except service.AccountError as exc:
        raise Conflict(str(exc)) from None
    session.commit()
    return user_view(user)


@router.patch("/{user_id}", response_model=UserView)
def update_user(user_id: int, body: UserUpdate, principal: PrincipalDep, session: SessionDep) -> dict:
    user = runs.get_row(session, User, user_id, "user")
    if user.id == principal.user_id and (body.disabled or (body.role and body.role != Role.admin)):
        raise WorkflowError("you cannot demote or disable your own account; ask another admin")
    if body.role is not None:
        user.role = body.role
    if body.disabled is not None:
        user.disabled = body.disabled
    if body.password is not None:
        service.set_password(session, user, body.password)
        user.must_change_password = user.id != principal.user_id  # a reset: the owner chooses the next one
    if body.must_change_password is not None:
        user.must_change_password = body.must_change_password
    session.add(user)
    session.commit()
    return user_view(user)
