"""Reward-program failures across SubprocVecEnv: the child ends the episode and reports the error in
`info`; the parent re-raises it as RewardRuntimeError (a child process cannot raise into the parent)."""

from __future__ import annotations

import gymnasium as gym
from stable_baselines3.common.vec_env import VecEnvWrapper

from learningflow.reward.errors import RewardRuntimeError

KEY = "reward_error"


class ReportRewardErrors(gym.Wrapper):
    """Child side: a RewardRuntimeError in step() ends the episode with the message in info."""

    def step(self, action):
        try:
            return self.env.step(action)
        except RewardRuntimeError as exc:
            return self.observation_space.sample(), 0.0, True, False, {KEY: str(exc), "outcome": "timeout"}


class RaiseRewardErrors(VecEnvWrapper):
    """Parent side: re-raise a reported reward error so the stage fails with the reward's own message."""

    def reset(self):
        return self.venv.reset()

    def step_wait(self):
        obs, rewards, dones, infos = self.venv.step_wait()
        for info in infos:
            if KEY in info:
                raise RewardRuntimeError(info[KEY])
        return obs, rewards, dones, infos
