"""The rule-based team's reward template and its weights: render code from weights, and read the weights
back from code written from it (the manual rewards are; a hand edit that only changed numbers still is).

A term whose weight is 0 and which the manual rewards lack (OPTIONAL) is left out of the code; code without it
reads as weight 0 with its parameters at their defaults."""

from __future__ import annotations

import re
from functools import lru_cache

from learningflow.agents.prompts import render
from learningflow.reward import extract_reward_code

TEMPLATE = "offline/reward_generation.md.j2"
NAMES = (
    "progress",
    "speed",
    "headway",
    "headway_s",
    "lane_change",
    "lane_gap",
    "lane_gap_s",
    "success",
    "collision",
    "timeout",
)
OPTIONAL = {"lane_gap": {"lane_gap": 0.0, "lane_gap_s": 1.0}}  # term -> its weights when the code lacks it
NUMBER = r"[0-9]+(?:\.[0-9]*)?(?:[eE][-+]?[0-9]+)?"


def render_reply(coefficients: dict[str, float], scenario: str) -> str:
    """The team's reply (text and one python block) for these weights."""
    return render(TEMPLATE, coefficients=coefficients, scenario=scenario)


def template_code(coefficients: dict[str, float], scenario: str) -> str:
    return extract_reward_code(render_reply(coefficients, scenario))


@lru_cache
def _pattern(scenario: str, without: tuple[str, ...] = ()) -> re.Pattern[str]:
    """The template's code as a regex (the OPTIONAL terms `without` left out): every weight a number group, the
    docstring any one line."""
    marks = {name: f"@{name}@" for name in NAMES}
    code = template_code(marks | dict.fromkeys(without, 0), scenario).strip()
    head, _, rest = code.partition("\n")
    _docstring, _, body = rest.partition("\n")
    regex = re.escape(head) + r"\n[^\n]*\n" + re.escape(body)
    for name, mark in marks.items():
        regex = regex.replace(re.escape(mark), f"(?P<{name}>{NUMBER})", 1)
    return re.compile(regex)


def read_coefficients(code: str, scenario: str) -> dict[str, float] | None:
    """The weights of reward code written from the template, or None for any other program."""
    for without in ((), tuple(OPTIONAL)):
        match = _pattern(scenario, without).fullmatch(code.strip())
        if match:
            absent = {name: v for term in without for name, v in OPTIONAL[term].items()}
            read = absent | {name: float(value) for name, value in match.groupdict().items()}
            return {name: read[name] for name in NAMES}
    return None
