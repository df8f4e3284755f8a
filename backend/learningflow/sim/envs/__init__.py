"""The paper's scenarios (and their harder settings) as highway-env subclasses, registered as gymnasium ids."""

import gymnasium as gym

from learningflow.sim.envs.merging import MergingEnv, MergingHardEnv
from learningflow.sim.envs.overtaking import OvertakingEnv, OvertakingHardEnv

ENV_CLASSES = {cls.SCENARIO: cls for cls in (MergingEnv, OvertakingEnv, MergingHardEnv, OvertakingHardEnv)}
ENV_IDS: dict[str, str] = {name: f"learningflow/{name.replace('_', '-')}-v0" for name in ENV_CLASSES}


def register_envs() -> None:
    """Register the gymnasium ids once (idempotent)."""
    for name, env_id in ENV_IDS.items():
        if env_id not in gym.registry:
            cls = ENV_CLASSES[name]
            gym.register(id=env_id, entry_point=f"{cls.__module__}:{cls.__name__}")


register_envs()

__all__ = [
    "ENV_CLASSES",
    "ENV_IDS",
    "MergingEnv",
    "MergingHardEnv",
    "OvertakingEnv",
    "OvertakingHardEnv",
    "register_envs",
]
