"""Safe reward code: decode one python block, validate and compile it, check it in a dry run."""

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
