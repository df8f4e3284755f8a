"""The parts of an OpenAI chat-completion response body we rely on, validated ourselves.

Servers (vLLM, Ollama, llama.cpp) add their own fields, so extra fields are ignored here;
what we need must be present with the right type or the reply is rejected as malformed.
"""

from __future__ import annotations

import json

from pydantic import BaseModel, ConfigDict, Field, ValidationError


class _Wire(BaseModel):
    model_config = ConfigDict(extra="ignore")


class WireMessage(_Wire):
    content: str | None = None


class WireChoice(_Wire):
    message: WireMessage
    finish_reason: str | None = None


class WireUsage(_Wire):
    prompt_tokens: int | None = None
    completion_tokens: int | None = None


class WireCompletion(_Wire):
    model: str | None = None
    choices: list[WireChoice] = Field(min_length=1)
    usage: WireUsage | None = None


class MalformedResponse(ValueError):
    """A 2xx body that is not a usable chat completion; the message says what is wrong."""


def parse_completion(body: str) -> tuple[WireCompletion, str]:
    """The validated completion and the text of its first choice."""
    try:
        data = json.loads(body)
    except json.JSONDecodeError as exc:
        excerpt = " ".join(body[:80].split())
        raise MalformedResponse(
            f"the body is not valid JSON ({exc.msg}, position {exc.pos}); it starts with {excerpt!r}"
        ) from None
    try:
        completion = WireCompletion.model_validate(data)
    except ValidationError as exc:
        where = "; ".join(f"{'.'.join(str(p) for p in e['loc']) or 'body'}: {e['msg']}" for e in exc.errors()[:3])
        raise MalformedResponse(f"the JSON is not a chat completion ({where})") from None
    text = completion.choices[0].message.content
    if text is None:
        raise MalformedResponse("choices[0].message.content is empty (a refusal or a tool call instead of text)")
    return completion, text
