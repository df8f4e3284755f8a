"""Login rate limiting: failed attempts per (client, username) in a sliding window, in process memory."""

from __future__ import annotations

import threading
import time
from collections import defaultdict, deque


class LoginLimiter:
    """Refuse further attempts once `limit` failures fell within `window_s`; success clears the key."""

    def __init__(self, limit: int, window_s: float):
        self.limit, self.window_s = limit, window_s
        self._failures: dict[tuple[str, str], deque[float]] = defaultdict(deque)
        self._lock = threading.Lock()

    def retry_after(self, client: str, username: str) -> float:
        """Seconds until another attempt is allowed (0 when allowed now)."""
        now = time.monotonic()
        with self._lock:
            stamps = self._failures.get((client, username.lower()))
            if not stamps:
                return 0.0
            while stamps and now - stamps[0] > self.window_s:
                stamps.popleft()
            if len(stamps) < self.limit:
                return 0.0
            return self.window_s - (now - stamps[0])

    def failed(self, client: str, username: str) -> None:
        with self._lock:
            self._failures[(client, username.lower())].append(time.monotonic())

    def succeeded(self, client: str, username: str) -> None:
        with self._lock:
            self._failures.pop((client, username.lower()), None)
