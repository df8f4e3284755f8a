"""Login rate limiting in process memory, sliding windows: failed attempts per (client, username), and per
username from any client (a guesser spreading over many addresses still meets the second)."""

from __future__ import annotations

import threading
import time
from collections import defaultdict, deque


class LoginLimiter:
    """Refuse further attempts once `limit` failures of a client at a username, or `account_limit` failures at
    the username from anywhere, fell within `window_s`; a success clears the client's key."""

    def __init__(self, limit: int, window_s: float, account_limit: int | None = None):
        self.limit, self.window_s = limit, window_s
        self.account_limit = account_limit or 4 * limit  # spread over clients, a guesser gets a few rounds more
        self._failures: dict[tuple[str, str], deque[float]] = defaultdict(deque)
        self._account: dict[str, deque[float]] = defaultdict(deque)
        self._lock = threading.Lock()

    def _wait(self, stamps: deque[float] | None, limit: int, now: float) -> float:
        if not stamps:
            return 0.0
        while stamps and now - stamps[0] > self.window_s:
            stamps.popleft()
        if len(stamps) < limit:
            return 0.0
        return self.window_s - (now - stamps[-limit])

    def retry_after(self, client: str, username: str) -> float:
        """Seconds until another attempt is allowed (0 when allowed now)."""
        now, name = time.monotonic(), username.lower()
        with self._lock:
            return max(
                self._wait(self._failures.get((client, name)), self.limit, now),
                self._wait(self._account.get(name), self.account_limit, now),
            )

    def failed(self, client: str, username: str) -> None:
        now, name = time.monotonic(), username.lower()
        with self._lock:
            self._failures[(client, name)].append(now)
            self._account[name].append(now)

    def succeeded(self, client: str, username: str) -> None:
        with self._lock:
            self._failures.pop((client, username.lower()), None)
