"""scoped_environ: the block sees the given variables, the caller gets its own back (also on error)."""

from __future__ import annotations

import os

import pytest
from learningflow.settings import scoped_environ


def test_scoped_environ_sets_unsets_and_restores(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("LF_TEST_KEPT", "caller")
    monkeypatch.setenv("LF_TEST_DROPPED", "caller")
    monkeypatch.delenv("LF_TEST_NEW", raising=False)
    seen: list[tuple[str | None, str | None, str | None]] = []

    def snapshot() -> None:
        seen.append(tuple(os.environ.get(k) for k in ("LF_TEST_KEPT", "LF_TEST_DROPPED", "LF_TEST_NEW")))

    with (
        pytest.raises(RuntimeError),
        scoped_environ({"LF_TEST_KEPT": "block", "LF_TEST_DROPPED": None, "LF_TEST_NEW": "block"}, snapshot),
    ):
        assert seen == [("block", None, "block")]
        raise RuntimeError("the block fails")
    assert seen == [("block", None, "block"), ("caller", "caller", None)]
    assert "LF_TEST_NEW" not in os.environ
