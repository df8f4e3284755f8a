"""The paper's scenarios as highway-env subclasses, registered as gymnasium ids."""

import gymnasium as gym

from learningflow.sim.envs.merging import MergingEnv
from learningflow.sim.envs.overtaking import OvertakingEnv

ENV_IDS: dict[str, str] = {
    "merging": "learningflow/merging-v0",
    "overtaking": "learningflow/overtaking-v0",
}
ENV_CLASSES = {"merging": MergingEnv, "overtaking": OvertakingEnv}


def register_envs() -> None:
    """Register the gymnasium ids once (idempotent)."""
    for name, env_id in ENV_IDS.items():
        if env_id not in gym.registry:
            cls = ENV_CLASSES[name]
            gym.register(id=env_id, entry_point=f"{cls.__module__}:{cls.__name__}")


register_envs()

__all__ = ["ENV_CLASSES", "ENV_IDS", "MergingEnv", "OvertakingEnv", "register_envs"]
