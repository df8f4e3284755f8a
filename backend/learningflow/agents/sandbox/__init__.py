"""Safe reward code: decode one python block, validate and compile it, check it in a dry run.

Layers: `extract_reward_code` (one fenced block) -> `compile_reward` (AST allowlist, then
RestrictedPython with curated builtins, `math` and a scalar `np`; per-call work and size guards)
-> `check_reward` (the same compile plus a dry run in a resource-limited subprocess over
recorded states and probes, and magnitude warnings). In-process calls are bounded in loop work
and memory built, not in wall time: C-level scans (`x in big_list`) are not counted, so a slow
branch the dry run never reaches can cost up to a fraction of a second per call.
"""

from learningflow.agents.sandbox.check import DryRunLimits, RewardCheckReport, check_reward
from learningflow.agents.sandbox.errors import (
    RewardCodeError,
    RewardRuntimeError,
    SandboxEnvironmentError,
)
from learningflow.agents.sandbox.extract import extract_reward_code
from learningflow.agents.sandbox.program import RewardProgram, check_result, compile_reward

__all__ = [
    "DryRunLimits",
    "RewardCheckReport",
    "check_reward",
    "RewardCodeError",
    "RewardProgram",
    "RewardRuntimeError",
    "SandboxEnvironmentError",
    "check_result",
    "compile_reward",
    "extract_reward_code",
]
