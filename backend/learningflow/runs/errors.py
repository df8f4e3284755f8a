"""What a run operation refuses, with the HTTP status the API answers it with."""

from __future__ import annotations

from typing import TypeVar

from sqlmodel import Session

from learningflow.reward import EditCheck
from learningflow.store.models import Run

Row = TypeVar("Row")


class WorkflowError(Exception):
    status_code = 400

    def payload(self) -> dict:
        return {"detail": str(self)}


class NotFound(WorkflowError):
    status_code = 404


class Conflict(WorkflowError):
    status_code = 409


class Invalid(WorkflowError):
    """A well-formed body naming something unusable here (another run's episode, a missing reward): 422, shaped
    like FastAPI's own validation errors (a list naming the field), as the API schema documents every 422."""

    status_code = 422

    def __init__(self, message: str, field: str = ""):
        super().__init__(f"{field}: {message}" if field else message)
        self.message, self.field = message, field

    def payload(self) -> dict:
        loc = ["body", *self.field.split(".")] if self.field else ["body"]
        return {"detail": [{"loc": loc, "msg": self.message, "type": "value_error"}]}


class RejectedEdit(WorkflowError):
    """A reviewer's edited reward failed its checks; the errors carry editor line numbers."""

    status_code = 422

    def __init__(self, check: EditCheck):
        super().__init__(check.summary)
        self.check = check

    def payload(self) -> dict:
        return {"detail": str(self), "errors": self.check.to_dict()["errors"]}


def get_row(session: Session, table: type[Row], row_id: int, what: str) -> Row:
    """The row of `table` with this id, or NotFound naming it ("proposal 7 does not exist")."""
    row = session.get(table, row_id)
    if row is None:
        raise NotFound(f"{what} {row_id} does not exist")
    return row


def get_run(session: Session, run_id: int) -> Run:
    return get_row(session, Run, run_id, "run")
