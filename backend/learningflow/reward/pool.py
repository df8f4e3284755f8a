"""Warm dry-run processes: a few children started ahead, each already past the interpreter start and the
imports and waiting for one request on stdin, so a reviewer's edit check does not pay a cold start.

Each child runs one untrusted program and exits (a program that kills or poisons its process can never touch
the next check); taking one starts its replacement at once. The child limits itself after reading the request
exactly as a cold one does (`reward.dryrun`), so every hostile program fails the same way.
"""

from __future__ import annotations

import os
import subprocess
import threading
from collections import deque
from collections.abc import Callable, Sequence

DEFAULT_SIZE = 2  # LEARNINGFLOW_SANDBOX_WARM: children kept waiting (0: every check starts a cold one)


class WarmPool:
    """Processes of one command kept started; `take` hands one out and starts its replacement."""

    def __init__(self, command: Sequence[str], env: Callable[[], dict[str, str]], cwd: str, size: int):
        self.command, self.env, self.cwd, self.size = list(command), env, cwd, size
        self._ready: deque[subprocess.Popen] = deque()
        self._lock = threading.Lock()

    def _start(self) -> subprocess.Popen:
        return subprocess.Popen(
            self.command,
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=self.env(),
            cwd=self.cwd,
        )

    def fill(self) -> None:
        """Start children until `size` wait (a dead one, e.g. killed from outside, is dropped)."""
        with self._lock:
            self._ready = deque(p for p in self._ready if p.poll() is None)
            while len(self._ready) < self.size:
                self._ready.append(self._start())

    def take(self) -> subprocess.Popen:
        """A started child for one request (a cold one when none waits); the pool is refilled at once."""
        with self._lock:
            while self._ready:
                proc = self._ready.popleft()
                if proc.poll() is None:
                    break
            else:
                proc = self._start()
        if self.size:
            self.fill()
        return proc


_pools: dict[tuple, WarmPool] = {}


def pool_for(command: Sequence[str], env: Callable[[], dict[str, str]], cwd: str) -> WarmPool:
    """The process-wide pool of this command (sized by LEARNINGFLOW_SANDBOX_WARM, default 2)."""
    key = (tuple(command), cwd)
    if key not in _pools:
        size = int(os.environ.get("LEARNINGFLOW_SANDBOX_WARM", DEFAULT_SIZE))
        _pools[key] = WarmPool(command, env, cwd, max(0, size))
    return _pools[key]
