"""`learningflow bench train`: PPO timesteps/s on overtaking (high density) with 1 and 2 env processes,
SB3 PPO on stock highway-fast-v0 with the same settings, and evaluation episodes/s.

Run: `learningflow bench train [--json]` or `python -m learningflow.cli.bench_train [--json]`.
Setup (env start, model build) is not timed; each figure is timesteps over the wall time of `learn`.
"""

from __future__ import annotations

import json
import os
import sys
import tempfile
import time
from pathlib import Path

import torch

from learningflow.rl.algorithms import build_model
from learningflow.rl.checkpoint import TrainState, save_checkpoint
from learningflow.rl.envs import build_vec_env
from learningflow.rl.evaluation import evaluate_matrix
from learningflow.rl.settings import AlgoSettings

CELL = "high/random"
TIMESTEPS = 768  # 6 PPO rollouts of 128 steps with one env, 3 with two
EVAL_EPISODES = 3  # per cell, 2 scenarios x 4 densities


def _cpu_seconds(env) -> float:
    """CPU time of this process and of the env processes (Linux /proc), to see what the machine gave us."""
    total = time.process_time()
    for proc in getattr(env, "processes", []):
        fields = Path(f"/proc/{proc.pid}/stat").read_text().rsplit(")", 1)[1].split()
        total += (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")  # utime + stime
    return total


def _rate(env, settings: AlgoSettings) -> tuple[float, float, object]:
    """Timesteps/s of `learn`, and the cores it used on average (CPU seconds / wall seconds)."""
    model = build_model(settings, env, seed=0)
    model.learn(settings.n_steps * env.num_envs)  # warm-up: first resets, first update
    t0, c0 = time.perf_counter(), _cpu_seconds(env)
    model.learn(TIMESTEPS, reset_num_timesteps=False)
    wall = time.perf_counter() - t0
    return TIMESTEPS / wall, (_cpu_seconds(env) - c0) / wall, model


def _stock_rate(settings: AlgoSettings) -> float:
    import gymnasium as gym
    import highway_env  # noqa: F401  (registers the ids)
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv

    env = DummyVecEnv([lambda: gym.make("highway-fast-v0")])
    arch = list(settings.net_arch)
    model = PPO(
        "MlpPolicy",
        env,
        learning_rate=settings.actor_lr,
        n_steps=settings.n_steps,
        batch_size=settings.batch_size,
        n_epochs=settings.n_epochs,
        gamma=settings.gamma,
        clip_range=settings.clip_range,
        policy_kwargs={"net_arch": {"pi": arch, "vf": arch}},
        seed=0,
        device="cpu",
    )
    model.learn(settings.n_steps)
    t0 = time.perf_counter()
    model.learn(TIMESTEPS, reset_num_timesteps=False)
    rate = TIMESTEPS / (time.perf_counter() - t0)
    env.close()
    return rate


def run(json_output: bool = False) -> dict:
    torch.set_num_threads(1)
    settings = AlgoSettings()  # the paper's PPO
    rates, cores = {}, {}
    model = None
    for n in (1, 2):
        env = build_vec_env("overtaking", reward_code=None, cell=CELL, eps=0.0, seed=0, n_envs=n)
        try:
            rates[n], cores[n], trained = _rate(env, settings)
            model = model or trained
        finally:
            env.close()
    stock = _stock_rate(settings)
    with tempfile.TemporaryDirectory(prefix="lf-bench-") as tmp:
        ckpt = Path(tmp) / "policy.zip"
        save_checkpoint(model, TrainState(algorithm="ppo", scenario="overtaking"), ckpt)
        matrix = evaluate_matrix(ckpt, ["overtaking", "merging"], episodes=EVAL_EPISODES, processes=2)
    result = {
        "ppo_overtaking_high_1env_steps_s": round(rates[1], 1),
        "ppo_overtaking_high_2env_steps_s": round(rates[2], 1),
        "ppo_stock_highway_fast_1env_steps_s": round(stock, 1),
        "scaling_2v1": round(rates[2] / rates[1], 2),
        "ratio_vs_stock": round(rates[1] / stock, 2),
        "cores_used_1env": round(cores[1], 2),
        "cores_used_2env": round(cores[2], 2),
        "eval_episodes_s": round(matrix.episodes_per_second, 2),
        "eval_episodes": sum(c.episodes for c in matrix.cells),
        "timesteps": TIMESTEPS,
        "cores": os.cpu_count(),
        "load_avg_1m": round(os.getloadavg()[0], 2),
    }
    width = max(map(len, result))
    for key, value in result.items():
        print(f"{key:<{width}}  {value}")
    if json_output:
        print(json.dumps(result))
    return result


if __name__ == "__main__":
    run("--json" in sys.argv[1:])
