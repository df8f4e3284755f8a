"""The local OpenAI-compatible test server itself: script order, recording, canned replies."""

from __future__ import annotations

import re

import httpx

from tests.support import openai_server as script


def test_replies_in_script_order_and_records_requests(openai_server):
    openai_server.enqueue(script.completion("one"), script.error(500, "boom"))
    url = f"{openai_server.base_url}/chat/completions"
    body = {"model": "m1", "messages": [{"role": "user", "content": "hi"}]}
    first = httpx.post(url, json=body, headers={"Authorization": "Bearer k"})
    assert first.status_code == 200
    assert first.json()["model"] == "m1"  # echoed when the script leaves it open
    assert first.json()["choices"][0]["message"]["content"] == "one"
    second = httpx.post(url, json=body)
    assert second.status_code == 500 and second.json()["error"]["message"] == "boom"
    empty = httpx.post(url, json=body)
    assert empty.status_code == 418 and "no scripted reply" in empty.text
    assert [r.body for r in openai_server.requests] == [body] * 3
    assert openai_server.requests[0].headers["authorization"] == "Bearer k"
    openai_server.reset()
    assert openai_server.requests == [] and openai_server.remaining == 0


def test_canned_reward_replies_have_the_advertised_shape():
    fence = re.compile(r"```python\n(.*?)```", re.DOTALL)
    assert len(fence.findall(script.REWARD_OK)) == 1
    assert len(fence.findall(script.TWO_CODE_BLOCKS)) == 2
    assert fence.findall(script.NO_CODE_BLOCK) == [] and "```" not in script.PLAIN_TEXT
    assert "def reward(state)" not in script.WRONG_SIGNATURE
    [raising] = fence.findall(script.CODE_THAT_RAISES)
    assert "def reward(state)" in raising
    assert fence.findall(script.fenced_python("x = 1")) == ["x = 1\n"]
