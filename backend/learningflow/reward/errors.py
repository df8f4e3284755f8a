"""Errors of the reward sandbox: bad code (static), bad behaviour (runtime), broken infrastructure."""

from __future__ import annotations


class RewardCodeError(ValueError):
    """The reward code is rejected before it runs; `message` says what to change, `lineno` where."""

    def __init__(self, message: str, lineno: int | None = None) -> None:
        super().__init__(message if lineno is None else f"line {lineno}: {message}")
        self.message = message
        self.lineno = lineno


class RewardRuntimeError(RuntimeError):
    """The reward code ran but misbehaved (raised, broke a limit, or returned a bad result)."""

    def __init__(self, message: str, lineno: int | None = None) -> None:
        super().__init__(message if lineno is None else f"line {lineno}: {message}")
        self.message = message
        self.lineno = lineno


class SandboxEnvironmentError(RuntimeError):
    """The sandbox itself failed (could not start, no states); never blamed on the reward code."""
