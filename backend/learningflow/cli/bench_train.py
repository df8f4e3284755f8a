"""`learningflow bench train`: PPO timesteps/s on overtaking (high density) with 1 and 2 env processes,
SB3 PPO on stock highway-fast-v0 with the same settings, PPO on merging (high density) with today's traffic
stepping and with main's before issue 15 (`bench_sim_legacy`), and evaluation episodes/s (also both ways).

Run: `learningflow bench train [--json]` or `python -m learningflow.cli.bench_train [--json]`.
Setup (env start, model build, a warm-up rollout) is not timed. The three setups take turns, ROUNDS times,
each turn ROLLOUTS rollouts and updates; a rate is timesteps over the wall time of `learn`, and every figure
(rates and the per-round ratios) is the median over the rounds. In the same turns the 1- and 2-env vec envs are
stepped with random actions and no learner: `env_scaling_2v1` is what the machine gives the env stepping alone.
The learner's batched forward pass costs about the same for 2 envs as for 1, so the cheaper the learner, the
closer `scaling_2v1` comes down to `env_scaling_2v1`.
"""

from __future__ import annotations

import json
import os
import sys
import tempfile
import time
from contextlib import nullcontext
from pathlib import Path
from statistics import median

import numpy as np

from learningflow.rl.algorithms import build_model
from learningflow.rl.checkpoint import TrainState, save_checkpoint
from learningflow.rl.envs import build_vec_env
from learningflow.rl.evaluation import evaluate_cell, evaluate_matrix, matrix_jobs
from learningflow.rl.settings import AlgoSettings
from learningflow.rl.torch_setup import configure_torch

CELL = "high/random"
ROLLOUTS = 2  # PPO rollouts (n_steps per env, then an update) per measurement: 256 timesteps with one env
ROUNDS = 12  # alternating 1-env / 2-env measurements; each figure is the median over the rounds
EVAL_EPISODES = 3  # per cell, 2 scenarios x 4 densities
EVAL_ROUNDS = 3  # alternating in-process evaluations (high density, both scenarios), today's stepping vs the old


def _cpu_seconds(env) -> float:
    """CPU time of this process and of the env processes (Linux /proc), to see what the machine gave us."""
    total = time.process_time()
    for proc in getattr(env, "processes", []):
        fields = Path(f"/proc/{proc.pid}/stat").read_text().rsplit(")", 1)[1].split()
        total += (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")  # utime + stime
    return total


def _learn_rate(model, env) -> tuple[float, float]:
    """Timesteps/s of ROLLOUTS rollouts and updates, and the cores used (CPU seconds / wall seconds)."""
    steps = ROLLOUTS * model.n_steps * env.num_envs
    t0, c0 = time.perf_counter(), _cpu_seconds(env)
    model.learn(steps, reset_num_timesteps=False)
    wall = time.perf_counter() - t0
    return steps / wall, (_cpu_seconds(env) - c0) / wall


def _stock(settings: AlgoSettings):
    """SB3 PPO with the same settings on stock highway-fast-v0 (1 env, in this process)."""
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
        ent_coef=settings.ent_coef,
        policy_kwargs={"net_arch": {"pi": arch, "vf": arch}},
        seed=0,
        device="cpu",
    )
    return model, env


def _env_rate(env, steps: int) -> float:
    """Timesteps/s of stepping `env` with random actions and no learner (actions drawn before the clock starts)."""
    actions = [np.stack([env.action_space.sample() for _ in range(env.num_envs)]) for _ in range(steps)]
    t0 = time.perf_counter()
    for action in actions:
        env.step(action)
    return steps * env.num_envs / (time.perf_counter() - t0)


def _ratio(top: list[float], bottom: list[float]) -> list[float]:
    return [t / b for t, b in zip(top, bottom, strict=True)]


def _eval_rates(ckpt: Path) -> tuple[list[float], list[float]]:
    """Episodes/s of the same evaluation cells in this process, today's stepping and the old one, in turns."""
    from learningflow.cli.bench_sim_legacy import legacy_envs

    jobs = matrix_jobs(ckpt, ["merging", "overtaking"], ["high"], EVAL_EPISODES)
    new, old = [], []
    for _ in range(EVAL_ROUNDS):
        for rates, legacy in ((new, False), (old, True)):
            t0 = time.perf_counter()
            with legacy_envs() if legacy else nullcontext():
                episodes = sum(evaluate_cell(**job).episodes for job in jobs)
            rates.append(episodes / (time.perf_counter() - t0))
    return new, old


def run(json_output: bool = False) -> dict:
    from learningflow.cli.bench_sim_legacy import legacy_envs

    configure_torch()
    settings = AlgoSettings()  # the paper's PPO
    envs, models, bare = {}, {}, {}
    try:
        for n in (1, 2):
            envs[n] = build_vec_env("overtaking", reward_code=None, cell=CELL, eps=0.0, seed=0, n_envs=n)
            models[n] = build_model(settings, envs[n], seed=0)
            bare[n] = build_vec_env("overtaking", reward_code=None, cell=CELL, eps=0.0, seed=0, n_envs=n)
            bare[n].reset()
        models["stock"], envs["stock"] = _stock(settings)
        # Merging, one env in this process (DummyVecEnv), today's stepping and the old one.
        envs["merging"] = build_vec_env("merging", reward_code=None, cell=CELL, eps=0.0, seed=0, n_envs=1)
        with legacy_envs():
            envs["merging_legacy"] = build_vec_env("merging", reward_code=None, cell=CELL, eps=0.0, seed=0, n_envs=1)
        for key in ("merging", "merging_legacy"):
            models[key] = build_model(settings, envs[key], seed=0)
        for key, model in models.items():
            model.learn(settings.n_steps * envs[key].num_envs)  # warm-up: first resets, first update
        # Alternate the three setups in short turns, so a burst of load elsewhere (a noisy 2-core VM) hits
        # both sides of a ratio alike; every figure is the median over the rounds.
        rates: dict = {key: [] for key in models}
        cores: dict = {key: [] for key in models}
        env_rates: dict = {n: [] for n in bare}
        for _ in range(ROUNDS):
            for key, model in models.items():
                rate, used = _learn_rate(model, envs[key])
                rates[key].append(rate)
                cores[key].append(used)
            for n, env in bare.items():
                env_rates[n].append(_env_rate(env, ROLLOUTS * settings.n_steps))
    finally:
        for env in [*envs.values(), *bare.values()]:
            env.close()
    model = models[1]
    scaling, vs_stock = _ratio(rates[2], rates[1]), _ratio(rates[1], rates["stock"])
    env_scaling = _ratio(env_rates[2], env_rates[1])
    vs_legacy = _ratio(rates["merging"], rates["merging_legacy"])
    with tempfile.TemporaryDirectory(prefix="lf-bench-") as tmp:
        ckpt = Path(tmp) / "policy.zip"
        save_checkpoint(model, TrainState(algorithm="ppo", scenario="overtaking"), ckpt)
        matrix = evaluate_matrix(ckpt, ["overtaking", "merging"], episodes=EVAL_EPISODES, processes=2)
        eval_new, eval_old = _eval_rates(ckpt)
    result = {
        "ppo_overtaking_high_1env_steps_s": round(median(rates[1]), 1),
        "ppo_overtaking_high_2env_steps_s": round(median(rates[2]), 1),
        "ppo_stock_highway_fast_1env_steps_s": round(median(rates["stock"]), 1),
        "scaling_2v1": round(median(scaling), 2),
        "scaling_2v1_min": round(min(scaling), 2),
        "scaling_2v1_max": round(max(scaling), 2),
        "ratio_vs_stock": round(median(vs_stock), 2),
        "env_only_1env_steps_s": round(median(env_rates[1]), 1),
        "env_only_2env_steps_s": round(median(env_rates[2]), 1),
        "env_scaling_2v1": round(median(env_scaling), 2),
        "cores_used_1env": round(median(cores[1]), 2),
        "cores_used_2env": round(median(cores[2]), 2),
        "ppo_merging_high_1env_steps_s": round(median(rates["merging"]), 1),
        "ppo_merging_high_1env_steps_s_legacy": round(median(rates["merging_legacy"]), 1),
        "ratio_ppo_merging_vs_legacy": round(median(vs_legacy), 2),
        "eval_episodes_s": round(matrix.episodes_per_second, 2),
        "eval_1proc_episodes_s": round(median(eval_new), 2),
        "eval_1proc_episodes_s_legacy": round(median(eval_old), 2),
        "ratio_eval_vs_legacy": round(median(_ratio(eval_new, eval_old)), 2),
        "eval_episodes": sum(c.episodes for c in matrix.cells),
        "rounds": ROUNDS,
        "rollouts_per_round": ROLLOUTS,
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
