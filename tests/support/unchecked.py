"""A test build of the reward path with the Python-level checks switched off.

`compile_unchecked` runs reward code as plain Python (full builtins, any import) inside the same
`RewardProgram` runtime wrapper the product uses; `UncheckedEnvFactory` builds training env
processes with it. Only the operating-system layer stands between such code and the machine:
this is how the escape tests attack it. Never imported by the product.
"""

from __future__ import annotations

from learningflow.reward.guards import Budget
from learningflow.reward.program import FILENAME, RewardProgram
from learningflow.rl.envs import EnvFactory


def compile_unchecked(code: str) -> RewardProgram:
    namespace: dict = {}
    exec(compile(code, FILENAME, "exec"), namespace)  # noqa: S102 - the point of this module
    return RewardProgram(code, namespace["reward"], Budget(), lambda state: True)


class UncheckedEnvFactory(EnvFactory):
    """An env process whose reward code skipped the static checks."""

    def reward_fn(self):
        return compile_unchecked(self.reward_code)
