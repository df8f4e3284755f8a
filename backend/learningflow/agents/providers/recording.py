"""Wrap any provider and keep its calls as a transcript that ReplayProvider can re-run."""

from __future__ import annotations

import json
import threading
from pathlib import Path
from typing import Any

from learningflow.agents.providers.base import ChatMessage, ChatProvider, ChatResult, ProviderError


class RecordingProvider:
    """Delegates to `inner` and records every call (reply or error) in replay format."""

    def __init__(self, inner: ChatProvider) -> None:
        self.inner = inner
        self.name = inner.name
        self.model = inner.model
        self.is_llm = inner.is_llm
        self._entries: list[dict[str, Any]] = []
        self._lock = threading.Lock()

    def __repr__(self) -> str:
        return f"RecordingProvider({self.inner!r}, calls={len(self._entries)})"

    def complete(self, messages: list[ChatMessage], *, role: str) -> ChatResult:
        """The inner provider's result, recorded; a ProviderError is recorded and re-raised."""
        entry: dict[str, Any] = {"role": role, "messages": [dict(m) for m in messages]}
        try:
            result = self.inner.complete(messages, role=role)
        except ProviderError as err:
            self._append({**entry, "error": err.message, "kind": err.kind})
            raise
        self._append(
            {
                **entry,
                "response": result.text,
                "model": result.model,
                "prompt_tokens": result.prompt_tokens,
                "completion_tokens": result.completion_tokens,
                "latency_ms": result.latency_ms,
                "cost_usd": result.cost_usd,
            }
        )
        return result

    def _append(self, entry: dict[str, Any]) -> None:
        with self._lock:
            self._entries.append(entry)

    @property
    def transcript(self) -> list[dict[str, Any]]:
        """The calls so far, oldest first (a copy)."""
        with self._lock:
            return [dict(e) for e in self._entries]

    def save(self, path: str | Path) -> Path:
        """Write the transcript as JSON (the file ReplayProvider and replay_transcript take)."""
        target = Path(path)
        target.write_text(json.dumps(self.transcript, indent=2), encoding="utf-8")
        return target
