"""Re-run a recorded transcript: the recorded replies come back in order, per agent role."""

from __future__ import annotations

import json
import threading
import time
from collections import deque
from collections.abc import Sequence
from pathlib import Path

from pydantic import BaseModel, ConfigDict, TypeAdapter, model_validator

from learningflow.agents.providers.base import ChatMessage, ChatResult, ProviderError


class TranscriptEntry(BaseModel):
    """One recorded call: the role that asked and the reply it got (or the error it hit).

    Other recorded fields (prompt, latency, parsed result ...) are ignored, so an export of
    stored agent calls replays as it is.
    """

    model_config = ConfigDict(extra="ignore", frozen=True)

    role: str
    response: str | None = None
    error: str | None = None  # a recorded failure, raised again as a ProviderError
    model: str | None = None
    prompt_tokens: int | None = None
    completion_tokens: int | None = None

    @model_validator(mode="after")
    def _one_outcome(self) -> TranscriptEntry:
        if (self.response is None) == (self.error is None):
            raise ValueError("a transcript entry needs exactly one of 'response' or 'error'")
        return self


_ENTRIES = TypeAdapter(list[TranscriptEntry])


def load_transcript(source: Sequence[dict] | str | Path) -> list[TranscriptEntry]:
    """Entries from a list of dicts or a JSON file holding such a list."""
    if isinstance(source, str | Path):
        path = Path(source)
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, json.JSONDecodeError) as exc:
            raise ValueError(f"cannot read replay transcript {path}: {exc}") from None
    else:
        data = list(source)
    return _ENTRIES.validate_python(data)


class ReplayProvider:
    """A ChatProvider that answers from a transcript instead of a model.

    By default each role has its own queue (calls of different roles may interleave in any
    order); with strict_order=True the calls must come in exactly the recorded sequence.
    """

    name = "replay"

    def __init__(
        self,
        transcript: Sequence[dict] | str | Path,
        *,
        model: str = "replay",
        is_llm: bool = True,
        strict_order: bool = False,
    ) -> None:
        self.model = model
        self.is_llm = is_llm  # the recorded replies came from an LLM unless told otherwise
        self.strict_order = strict_order
        self._entries = load_transcript(transcript)
        self._sequence = deque(self._entries)
        self._by_role: dict[str, deque[TranscriptEntry]] = {}
        for entry in self._entries:
            self._by_role.setdefault(entry.role, deque()).append(entry)
        self._used: dict[str, int] = dict.fromkeys(self._by_role, 0)
        self._lock = threading.Lock()

    def __repr__(self) -> str:
        return f"ReplayProvider(entries={len(self._entries)}, strict_order={self.strict_order})"

    def remaining(self, role: str | None = None) -> int:
        """Replies not yet replayed, for one role or in total."""
        with self._lock:
            if role is None:
                return sum(len(q) for q in self._by_role.values())
            return len(self._by_role.get(role, ()))

    def complete(self, messages: list[ChatMessage], *, role: str) -> ChatResult:
        """The next recorded reply for this role."""
        started = time.perf_counter()
        with self._lock:
            entry = self._next(role)
        if entry.error is not None:
            raise ProviderError(
                f"replayed call for role {role!r} failed as recorded: {entry.error}",
                retryable=False,
                kind="replayed_error",
                attempts=1,
            )
        assert entry.response is not None
        return ChatResult(
            text=entry.response,
            model=entry.model or self.model,
            provider=self.name,
            prompt_tokens=entry.prompt_tokens,
            completion_tokens=entry.completion_tokens,
            latency_ms=(time.perf_counter() - started) * 1000,
            cost_usd=0.0,  # replaying costs nothing
        )

    def _next(self, role: str) -> TranscriptEntry:
        if role not in self._by_role:
            raise ProviderError(
                f"replay transcript has no call for role {role!r}; it records "
                f"{', '.join(sorted(self._by_role)) or 'no calls'}",
                retryable=False,
                kind="replay_role",
            )
        queue = self._by_role[role]
        if not queue:
            raise ProviderError(
                f"replay transcript exhausted for role {role!r}: all {self._used[role]} "
                "recorded replies were already used",
                retryable=False,
                kind="replay_exhausted",
            )
        if self.strict_order:
            expected = self._sequence[0] if self._sequence else None
            if expected is None or expected.role != role:
                position = len(self._entries) - len(self._sequence) + 1
                raise ProviderError(
                    f"replay out of order: call {position} of the transcript is for role "
                    f"{expected.role if expected else '(none)'!r}, but role {role!r} asked",
                    retryable=False,
                    kind="replay_role",
                )
            self._sequence.popleft()
        self._used[role] += 1
        return queue.popleft()
