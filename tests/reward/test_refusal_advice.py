"""Every refusal's advice works: the code rewritten as the message says passes the checks, and a limit the
advice names is the limit the checks enforce (both come from `reward.policy`)."""

from __future__ import annotations

import re

import pytest
from learningflow.reward import RewardCodeError, compile_reward
from learningflow.reward.policy import MAX_RANGE

from tests.reward.states import BASE

BODY = "def reward(state):\n{}\n    return total, {{'t': total}}\n"


def _code(*lines: str) -> str:
    return BODY.format("\n".join("    " + line for line in lines))


# (refused program, the same program rewritten as the refusal's message advises)
CASES = {
    "while": (
        _code("total = 0.0", "i = 0", "while i < 3:", "    total += 0.1", "    i += 1"),
        _code("total = 0.0", f"for i in range({MAX_RANGE}):", "    total += 0.0"),
    ),
    "import": (_code("import math", "total = math.sqrt(4.0)"), _code("total = math.sqrt(4.0)")),
    "lambda": (_code("f = lambda x: 2 * x", "total = f(state.speed)"), _code("total = 2 * state.speed")),
    "nested function": (
        _code("def f(x):", "    return 2 * x", "total = f(state.speed)"),
        _code("total = 2 * state.speed"),
    ),
    "try": (
        _code("try:", "    total = 1.0 / state.speed", "except ZeroDivisionError:", "    total = 0.0"),
        _code("total = 1.0 / state.speed if state.speed != 0 else 0.0"),
    ),
    "raise": (
        _code("total = 0.0", "if state.collided:", "    raise ValueError('crash')"),
        _code("total = 0.0", "if state.collided:", "    total = -10.0"),
    ),
    "f-string": (
        "def reward(state):\n    total = 0.0\n    return total, {f'speed': total}\n",
        "def reward(state):\n    total = 0.0\n    return total, {'speed': total}\n",
    ),
    "walrus": (_code("total = (x := state.speed) * 2"), _code("x = state.speed", "total = x * 2")),
    "del": (
        _code("c = {'a': 1.0, 'b': 2.0}", "del c['b']", "total = c['a']"),
        _code("c = {'a': 1.0, 'b': 2.0}", "c = {'a': c['a']}", "total = c['a']"),
    ),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_the_advice_of_a_refusal_passes_the_checks(name):
    refused, advised = CASES[name]
    with pytest.raises(RewardCodeError):
        compile_reward(refused)
    program = compile_reward(advised)
    total, components = program(BASE)
    assert isinstance(total, float) and set(components) <= {"t", "speed"}


def test_a_limit_named_in_advice_is_the_limit_enforced():
    with pytest.raises(RewardCodeError) as refused:
        compile_reward(CASES["while"][0])
    named = [int(n) for n in re.findall(r"n <= (\d+)", str(refused.value))]
    assert named == [MAX_RANGE]
    compile_reward(_code("total = 0.0", f"for i in range({MAX_RANGE}):", "    total += 0.0"))(BASE)
    with pytest.raises(Exception, match=str(MAX_RANGE)):  # one more element is refused at run time
        compile_reward(_code("total = 0.0", f"for i in range({MAX_RANGE + 1}):", "    total += 0.0"))(BASE)
