"""`learningflow users`: create accounts and API tokens from the command line (no web server needed)."""

from __future__ import annotations

import secrets
import sys
from typing import Annotated

import typer

from learningflow.store.models import Role

app = typer.Typer(help="Accounts: create users and API tokens in the configured database.")


@app.command()
def create(
    username: str,
    role: Annotated[Role, typer.Option(help="viewer, reviewer or admin.")] = Role.viewer,
    password_stdin: bool = typer.Option(False, help="Read the password from standard input (else a random one)."),
) -> None:
    """Create an account; without --password-stdin a random password is printed once."""
    from learningflow.auth.service import AccountError, create_user
    from learningflow.store.db import session_scope

    password = sys.stdin.readline().rstrip("\n") if password_stdin else secrets.token_urlsafe(12)
    try:
        with session_scope() as session:
            create_user(session, username, password, role)
    except AccountError as exc:
        raise typer.BadParameter(str(exc)) from None
    typer.echo(f"created {role.value} {username!r}" + ("" if password_stdin else f" with password {password}"))


@app.command()
def token(username: str, name: str = typer.Option("cli", help="What the token is for.")) -> None:
    """Create an API token for USERNAME and print it (only now; send it as 'Authorization: Bearer ...')."""
    from sqlmodel import select

    from learningflow.auth.service import create_token
    from learningflow.store.db import session_scope
    from learningflow.store.models import User

    with session_scope() as session:
        user = session.exec(select(User).where(User.username == username)).first()
        if user is None:
            raise typer.BadParameter(f"user {username!r} does not exist")
        _row, plain = create_token(session, user, name)
    typer.echo(plain)


@app.command()
def password(
    username: str,
    password_stdin: bool = typer.Option(False, help="Read the new password from standard input (else a random one)."),
) -> None:
    """Set a new password for USERNAME (signs out its browsers); without --password-stdin one is printed once."""
    from sqlmodel import select

    from learningflow.auth.service import AccountError, set_password
    from learningflow.store.db import session_scope
    from learningflow.store.models import User

    new = sys.stdin.readline().rstrip("\n") if password_stdin else secrets.token_urlsafe(12)
    try:
        with session_scope() as session:
            user = session.exec(select(User).where(User.username == username)).first()
            if user is None:
                raise typer.BadParameter(f"user {username!r} does not exist")
            set_password(session, user, new)
    except AccountError as exc:
        raise typer.BadParameter(str(exc)) from None
    typer.echo(f"password of {username!r} changed" + ("" if password_stdin else f" to {new}"))
