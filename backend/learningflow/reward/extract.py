"""Decoding an LLM response: exactly one fenced python block, never the raw text as code."""

from __future__ import annotations

import re

from learningflow.reward.errors import RewardCodeError

_FENCE = re.compile(r"^[ \t]*(`{3,}|~{3,})[ \t]*([^\s`]*)[^\n]*$")
_PYTHON_TAGS = frozenset({"python", "py", "python3"})


def extract_reward_code(response_text: str) -> str:
    """Return the body of the single ```python block; RewardCodeError if there are none or several."""
    blocks: list[tuple[str, int, str]] = []  # (tag, line of the opening fence, body)
    lines = response_text.splitlines()
    i = 0
    while i < len(lines):
        m = _FENCE.match(lines[i])
        if not m:
            i += 1
            continue
        fence, tag, start = m.group(1), m.group(2).lower(), i
        body: list[str] = []
        i += 1
        while i < len(lines) and not _closes(lines[i], fence):
            body.append(lines[i])
            i += 1
        if i == len(lines):
            raise RewardCodeError(
                f"the code block opened at line {start + 1} is never closed; end it with {fence}",
                start + 1,
            )
        blocks.append((tag, start + 1, "\n".join(body) + "\n"))
        i += 1

    python = [b for b in blocks if b[0] in _PYTHON_TAGS]
    if len(python) == 1:
        return python[0][2]
    if len(python) > 1:
        where = ", ".join(str(b[1]) for b in python)
        raise RewardCodeError(
            f"found {len(python)} ```python blocks (at lines {where}); answer with exactly one "
            "block containing the whole `def reward(state):`",
            python[1][1],
        )
    if blocks:
        tags = ", ".join(repr(b[0] or "untagged") for b in blocks)
        raise RewardCodeError(
            f"no ```python block found ({len(blocks)} other fenced block(s): {tags}); put the "
            "reward function in one block that starts with ```python",
            blocks[0][1],
        )
    raise RewardCodeError(
        "no ```python block found in the response; answer with the reward function in one "
        "block that starts with ```python and ends with ```"
    )


def _closes(line: str, fence: str) -> bool:
    stripped = line.strip()
    return stripped.startswith(fence[0] * len(fence)) and set(stripped) == {fence[0]}
