"""The rule-based team's reward template and its weights: render code from weights, and read the weights
back from code written from it (the manual rewards are; a hand edit that only changed numbers still is)."""

from __future__ import annotations

import re
from functools import lru_cache

from learningflow.agents.prompts import render
from learningflow.reward import extract_reward_code

TEMPLATE = "offline/reward_generation.md.j2"
NAMES = ("progress", "speed", "headway", "headway_s", "lane_change", "success", "collision", "timeout")
NUMBER = r"[0-9]+(?:\.[0-9]*)?(?:[eE][-+]?[0-9]+)?"


def render_reply(coefficients: dict[str, float], scenario: str) -> str:
    """The team's reply (text and one python block) for these weights."""
    return render(TEMPLATE, coefficients=coefficients, scenario=scenario)


def template_code(coefficients: dict[str, float], scenario: str) -> str:
    return extract_reward_code(render_reply(coefficients, scenario))


@lru_cache
def _pattern(scenario: str) -> re.Pattern[str]:
    """The template's code as a regex: every weight a number group, the docstring any one line."""
    marks = {name: f"@{name}@" for name in NAMES}
    code = template_code(marks, scenario).strip()
    head, _, rest = code.partition("\n")
    _docstring, _, body = rest.partition("\n")
    regex = re.escape(head) + r"\n[^\n]*\n" + re.escape(body)
    for name, mark in marks.items():
        regex = regex.replace(re.escape(mark), f"(?P<{name}>{NUMBER})", 1)
    return re.compile(regex)


def read_coefficients(code: str, scenario: str) -> dict[str, float] | None:
    """The weights of reward code written from the template, or None for any other program."""
    match = _pattern(scenario).fullmatch(code.strip())
    return {name: float(value) for name, value in match.groupdict().items()} if match else None
