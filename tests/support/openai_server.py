"""A real local OpenAI-compatible server for tests: uvicorn on a free port, scripted replies.

    with OpenAITestServer([completion("hello"), error(429), completion("again")]) as server:
        settings = LLMSettings(base_url=server.base_url, ...)
        ...
        assert server.requests[0].headers["authorization"] == "Bearer <key>"

Each POST /v1/chat/completions takes the next scripted reply from the queue; an empty queue
answers HTTP 418 (not retried by clients) so a test that asks too often fails loudly.
"""

from __future__ import annotations

import asyncio
import dataclasses
import json
import socket
import threading
import time
from collections import deque
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any, Self

import uvicorn
from fastapi import FastAPI, Request, Response

# --- scripted replies -------------------------------------------------------------------


@dataclass(frozen=True)
class Scripted:
    """One reply: status, body (a dict is sent as JSON), extra headers and a delay before it."""

    status: int = 200
    body: dict[str, Any] | str | bytes = b""
    content_type: str = "application/json"
    headers: dict[str, str] = field(default_factory=dict)
    delay_s: float = 0.0


def completion(
    text: str,
    *,
    model: str | None = None,
    prompt_tokens: int | None = 42,
    completion_tokens: int | None = 17,
    finish_reason: str = "stop",
) -> Scripted:
    """A normal chat completion; model None echoes the requested model, tokens None omit usage."""
    body: dict[str, Any] = {
        "id": "chatcmpl-test",
        "object": "chat.completion",
        "created": 1_700_000_000,
        "model": model,
        "choices": [
            {
                "index": 0,
                "message": {"role": "assistant", "content": text},
                "finish_reason": finish_reason,
            }
        ],
    }
    if prompt_tokens is not None and completion_tokens is not None:
        body["usage"] = {
            "prompt_tokens": prompt_tokens,
            "completion_tokens": completion_tokens,
            "total_tokens": prompt_tokens + completion_tokens,
        }
    return Scripted(body=body)


def error(status: int, message: str | None = None, *, retry_after: float | None = None) -> Scripted:
    """An OpenAI-style error body with this status (429, 500, 401 ...)."""
    kind = {429: "rate_limit_exceeded", 401: "invalid_api_key"}.get(status, "server_error")
    body = {"error": {"message": message or f"scripted HTTP {status}", "type": kind, "code": kind}}
    headers = {"retry-after": f"{retry_after:g}"} if retry_after is not None else {}
    return Scripted(status=status, body=body, headers=headers)


def malformed_json() -> Scripted:
    """HTTP 200, JSON content type, a body cut off mid-object."""
    return Scripted(body=b'{"id": "chatcmpl-broken", "choices": [{"message": {"content": "hal')


def not_a_completion() -> Scripted:
    """HTTP 200 with valid JSON that is not a chat completion (no choices)."""
    return Scripted(body={"id": "chatcmpl-odd", "object": "chat.completion", "choices": []})


def delayed(reply: Scripted, delay_s: float) -> Scripted:
    """The same reply sent after delay_s seconds (longer than the client timeout = a timeout)."""
    return dataclasses.replace(reply, delay_s=delay_s)


# --- canned reply texts, shaped like what an LLM writes for the reward agent -------------

PLAIN_TEXT = (
    "The success rate rose from 41% to 63% on medium density while collisions stayed flat; "
    "the speed component dominates the return, so the collision penalty should weigh more."
)

REWARD_OK = """Analysis: collisions dominate failures, so the penalty grows and progress is kept.

```python
def reward(state):
    progress = 0.5 * state.progress
    speed = 0.2 * min(state.speed / state.speed_limit, 1.0)
    collision = -10.0 if state.collided else 0.0
    success = 10.0 if state.success else 0.0
    components = {"progress": progress, "speed": speed, "collision": collision,
                  "success": success}
    return sum(components.values()), components
```
"""

NO_CODE_BLOCK = (
    "I would increase the collision penalty to -10 and keep the progress term at 0.5; the "
    "reward is the sum of progress, speed, collision and success terms."
)

TWO_CODE_BLOCKS = """First version:

```python
def reward(state):
    return state.progress, {"progress": state.progress}
```

A better one:

```python
def reward(state):
    c = {"progress": state.progress, "collision": -5.0 if state.collided else 0.0}
    return sum(c.values()), c
```
"""

WRONG_SIGNATURE = """```python
def compute_reward(obs, action, info):
    return obs[0], {"progress": obs[0]}
```
"""

CODE_THAT_RAISES = """```python
def reward(state):
    ratio = state.front_gap / (state.speed - state.speed)
    return ratio, {"gap": ratio}
```
"""

CURRICULUM_JSON = '{"cell": "medium/normal", "rationale": "success above 90% on low density"}'


def fenced_python(code: str, *, prose: str = "Here is the reward function.") -> str:
    """A reply holding exactly one fenced python block with this code."""
    return f"{prose}\n\n```python\n{code.rstrip()}\n```\n"


# --- the server --------------------------------------------------------------------------


@dataclass(frozen=True)
class RecordedRequest:
    """What the server received: path, headers (lower-case names) and the JSON body."""

    method: str
    path: str
    headers: dict[str, str]
    body: Any


class OpenAITestServer:
    """uvicorn in a background thread serving POST /v1/chat/completions from a reply queue."""

    def __init__(self, replies: Iterable[Scripted] = (), *, host: str = "127.0.0.1") -> None:
        self._queue: deque[Scripted] = deque(replies)
        self._requests: list[RecordedRequest] = []
        self._lock = threading.Lock()
        self._stopping = threading.Event()
        self._host = host
        self._port: int | None = None
        self._server: uvicorn.Server | None = None
        self._thread: threading.Thread | None = None
        self.app = self._build_app()

    # public surface

    @property
    def base_url(self) -> str:
        """The URL to give a client as base_url, e.g. http://127.0.0.1:54321/v1."""
        if self._port is None:
            raise RuntimeError("server not started; use it as a context manager")
        return f"http://{self._host}:{self._port}/v1"

    def enqueue(self, *replies: Scripted) -> None:
        """Append replies to the script."""
        with self._lock:
            self._queue.extend(replies)

    def reset(self) -> None:
        """Forget the script and the recorded requests (to reuse one server across tests)."""
        with self._lock:
            self._queue.clear()
            self._requests.clear()

    @property
    def requests(self) -> list[RecordedRequest]:
        """Every request received so far, in order (a copy)."""
        with self._lock:
            return list(self._requests)

    @property
    def remaining(self) -> int:
        """Scripted replies not yet sent."""
        with self._lock:
            return len(self._queue)

    def __enter__(self) -> Self:
        sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        sock.bind((self._host, 0))
        self._port = sock.getsockname()[1]
        config = uvicorn.Config(
            self.app,
            log_level="warning",
            access_log=False,
            lifespan="off",
            timeout_graceful_shutdown=1,
        )
        self._server = uvicorn.Server(config)
        self._thread = threading.Thread(
            target=self._server.run,
            kwargs={"sockets": [sock]},
            name="openai-test-server",
            daemon=True,
        )
        self._thread.start()
        deadline = time.monotonic() + 10
        while not self._server.started:
            if not self._thread.is_alive() or time.monotonic() > deadline:
                raise RuntimeError("OpenAI test server did not start")
            time.sleep(0.005)
        return self

    def __exit__(self, *exc_info: object) -> None:
        self._stopping.set()  # cut scripted delays short
        if self._server is not None:
            self._server.should_exit = True
        if self._thread is not None:
            self._thread.join(timeout=5)

    # the app

    def _build_app(self) -> FastAPI:
        app = FastAPI(title="OpenAI-compatible test server")

        @app.post("/v1/chat/completions")
        async def chat_completions(request: Request) -> Response:
            raw = await request.body()
            try:
                body: Any = json.loads(raw)
            except ValueError:
                body = raw.decode("utf-8", "replace")
            with self._lock:
                self._requests.append(RecordedRequest(request.method, request.url.path, dict(request.headers), body))
                reply = self._queue.popleft() if self._queue else None
            if reply is None:
                return _json(
                    418, {"error": {"message": "test server: no scripted reply left", "type": "script_exhausted"}}
                )
            await self._pause(reply.delay_s)
            return self._render(reply, body)

        @app.get("/v1/models")
        async def models() -> Response:
            return _json(200, {"object": "list", "data": [{"id": "test-model", "object": "model"}]})

        return app

    async def _pause(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while not self._stopping.is_set() and time.monotonic() < end:
            await asyncio.sleep(min(0.02, max(0.0, end - time.monotonic())))

    @staticmethod
    def _render(reply: Scripted, request_body: Any) -> Response:
        content = reply.body
        if isinstance(content, dict):
            content = dict(content)
            if "model" in content and content["model"] is None:
                asked = request_body.get("model") if isinstance(request_body, dict) else None
                content["model"] = asked or "test-model"
            content = json.dumps(content)
        return Response(
            content=content,
            status_code=reply.status,
            media_type=reply.content_type,
            headers=reply.headers,
        )


def _json(status: int, body: dict[str, Any]) -> Response:
    return Response(content=json.dumps(body), status_code=status, media_type="application/json")
