"""The reward program, below the agents that write it and the trainer that runs it.

Safe reward code: decode one python block, validate and compile it, check it in a dry run.

Layers: `extract_reward_code` (one fenced block) -> `compile_reward` (AST allowlist, then
RestrictedPython with curated builtins, `math` and a scalar `np`; per-call work and size guards)
-> `check_reward` (the same compile plus a dry run in a resource-limited subprocess over
recorded states and probes, and magnitude warnings). In-process calls are bounded in loop work
and memory built, not in wall time: C-level scans (`x in big_list`) are not counted, so a slow
branch the dry run never reaches can cost up to a fraction of a second per call.
"""

from learningflow.reward.check import DryRunLimits, RewardCheckReport, check_reward
from learningflow.reward.diff import unified_diff
from learningflow.reward.edit import EditCheck, EditError, check_edit
from learningflow.reward.errors import (
    RewardCodeError,
    RewardRuntimeError,
    SandboxEnvironmentError,
)
from learningflow.reward.extract import extract_reward_code
from learningflow.reward.program import RewardProgram, check_result, code_hash, compile_reward

__all__ = [
    "EditCheck",
    "EditError",
    "check_edit",
    "code_hash",
    "unified_diff",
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
