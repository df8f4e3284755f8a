"""The one check of a reviewer's edited reward program: the full gate (`check_reward`) with its errors
placed on editor lines, used by the editor's live check and by the approval alike."""

from __future__ import annotations

import re
from dataclasses import asdict, dataclass, field

from learningflow.reward.check import check_reward
from learningflow.reward.errors import SandboxEnvironmentError

_LINE = re.compile(r"^line (\d+): ")


@dataclass(frozen=True)
class EditError:
    line: int | None  # 1-based line of the edited code, None when the error has no line
    message: str


@dataclass
class EditCheck:
    """Verdict on an edit: errors block the approval, warnings inform the reviewer."""

    ok: bool
    errors: list[EditError] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)

    @property
    def summary(self) -> str:
        error = self.errors[0] if self.errors else None
        first = (f"line {error.line}: " if error and error.line else "") + (
            error.message if error else "it failed its checks"
        )
        return f"edited reward code is rejected: {first}"

    def to_dict(self) -> dict:
        return asdict(self)


def check_edit(code: str, scenario: str) -> EditCheck:
    """Validate and dry-run edited reward code; a broken sandbox blocks too, saying it is not the code."""
    try:
        report = check_reward(code, scenario)
    except SandboxEnvironmentError as exc:
        return EditCheck(ok=False, errors=[EditError(None, f"the sandbox could not run: {exc}")])
    errors = []
    for text in report.errors:
        m = _LINE.match(text)  # the line moves to its own field: the editor shows "Line 4: <message>" once
        errors.append(EditError(int(m.group(1)), text[m.end() :]) if m else EditError(None, text))
    return EditCheck(ok=report.ok, errors=errors, warnings=list(report.warnings))
