"""Vectorized training environments: scenario + reward program + eps-greedy curriculum + action wrapper."""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Annotated

from pydantic import Field
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecEnv

from learningflow.reward.isolation import enabled as isolation_enabled
from learningflow.rl.actions import ACTION_WRAPPERS
from learningflow.rl.curriculum import EpsGreedyCurriculum, Rehearsal
from learningflow.rl.isolated_vec_env import IsolatedSubprocVecEnv
from learningflow.rl.reward_errors import RaiseRewardErrors, ReportRewardErrors
from learningflow.sim.curriculum import CurriculumCell

MAX_N_ENVS = 32  # environment processes one stage may train with (each a process of its own)
# A run's environment processes, fixed when it is created: PPO's rollout is n_steps x n_envs and env i plays
# seed + i, so the number is part of the learner and every stage, on any worker, must train with the same one.
NEnvs = Annotated[
    int,
    Field(
        ge=1,
        le=MAX_N_ENVS,
        description="environment processes every stage of the run trains with, fixed when it is created (PPO's "
        "rollout is n_steps x n_envs); default: the cores of the process creating it (LEARNINGFLOW_N_ENVS overrides)",
    ),
]
ENV_MEMORY_MB = 1024  # address space an isolated env process may add to what it maps after start-up


# Imported once by the forkserver, so each env or evaluation process forks with them loaded (about 40 ms
# to start instead of 1.7 s of imports per process, every stage).
FORKSERVER_PRELOAD = ["learningflow.rl.envs", "learningflow.rl.algorithms", "learningflow.sim.scenarios"]


def preload_forkserver() -> None:
    """Set the forkserver's preloaded modules (effective until it starts; harmless afterwards)."""
    multiprocessing.set_forkserver_preload(FORKSERVER_PRELOAD)


def default_n_envs() -> int:
    """One environment process per core available to this process; LEARNINGFLOW_N_ENVS overrides it."""
    override = os.environ.get("LEARNINGFLOW_N_ENVS", "").strip()
    if override:
        if not override.isdigit() or int(override) < 1:
            raise ValueError(f"LEARNINGFLOW_N_ENVS must be a positive integer, got {override!r}")
        return int(override)
    return max(1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1)


@dataclass(frozen=True)
class EnvFactory:
    """Builds one training env in whichever process runs it (picklable for SubprocVecEnv)."""

    scenario: str
    reward_code: str | None  # None: the scenario's manual reward
    cell: str
    eps: float
    seed: int
    algorithm: str
    pool: tuple[str, ...] = ()
    rehearsal: Rehearsal = Rehearsal()  # cells replayed beside `cell`
    env_config: tuple[tuple[str, object], ...] = ()
    cpu: int | None = None  # pin the env process to this core (SubprocVecEnv with one env per core)
    isolate: bool = False  # restrict the env process (reward/isolation.py) once the env is built

    def reward_fn(self):
        """The compiled reward program (None: the scenario's manual reward)."""
        if self.reward_code is None:
            return None
        from learningflow.reward import compile_reward

        return compile_reward(self.reward_code)

    def __call__(self):
        from learningflow.sim.scenarios import make_env

        if self.cpu is not None and hasattr(os, "sched_setaffinity"):
            # The learner wakes every env process after each step, and the scheduler tends to wake them on
            # the learner's core, where they queue until rebalanced; one core each keeps the step parallel.
            os.sched_setaffinity(0, {self.cpu})

        if self.isolate and self.reward_code is not None:
            from learningflow.reward.isolation import CpuLimited

            # Compiled at its first call: after isolate() below and after the trainer's handshake, so no
            # reward code runs before the process is restricted and the trainer reads only plain data.
            reward_fn = CpuLimited(CompiledOnFirstCall(self.reward_fn))
        else:
            reward_fn = self.reward_fn()
        env = make_env(self.scenario, reward_fn=reward_fn, config=dict(self.env_config) or None)
        pool = [CurriculumCell.parse_key(k) for k in self.pool] or None
        env = EpsGreedyCurriculum(
            env,
            CurriculumCell.parse_key(self.cell),
            self.eps,
            seed=self.seed,
            pool=pool,
            rehearsal=self.rehearsal,
        )
        wrapper = ACTION_WRAPPERS[self.algorithm]
        env = Monitor(ReportRewardErrors(wrapper(env) if wrapper else env))
        if self.isolate:  # everything is imported and built: from here on the process only steps
            from learningflow.reward.isolation import isolate

            compile_traffic_kernels(self.scenario)
            isolate(memory_mb=ENV_MEMORY_MB)
        return env


def compile_traffic_kernels(scenario: str) -> None:
    """Step a throwaway env of the scenario so numba compiles (or loads) the traffic kernels now.

    numba compiles a kernel at its first call and writes its cache beside the code; an isolated process
    may write only its run's directory, so the first call must come before `isolate()`. The throwaway
    env leaves the real one's random state untouched (about 5 ms once the kernels are cached).
    """
    from learningflow.sim.scenarios import make_env

    env = make_env(scenario, cell="high/random")  # the densest traffic: every kernel runs
    env.reset(seed=0)
    env.action_space.seed(0)
    for _ in range(2):
        env.step(env.action_space.sample())
    env.close()


class CompiledOnFirstCall:
    """A reward program built by `build()` when it is first called."""

    def __init__(self, build) -> None:
        self._build, self._program = build, None

    def __call__(self, state):
        if self._program is None:
            from learningflow.reward.errors import RewardCodeError, RewardRuntimeError

            try:
                self._program = self._build()
            except RewardCodeError as exc:
                raise RewardRuntimeError(exc.message, exc.lineno) from None
        return self._program(state)


def build_vec_env(
    scenario: str,
    *,
    reward_code: str | None,
    cell: str,
    eps: float,
    seed: int,
    algorithm: str = "ppo",
    n_envs: int | None = None,
    pool: Sequence[str] = (),
    rehearsal: Rehearsal | None = None,
    env_config: dict | None = None,
) -> VecEnv:
    """SubprocVecEnv with one env per core (DummyVecEnv for one); env i seeds its curriculum with seed+i."""
    CurriculumCell.parse_key(cell)  # fail here, not in a child process
    rehearsal = (rehearsal or Rehearsal()).without(cell)
    n = n_envs or default_n_envs()
    cpus = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else []
    pin = 1 < n <= len(cpus)  # more env processes than cores: leave the placement to the scheduler
    # Reward code runs in env processes only, each restricted by the OS layer (one env included);
    # the scenario's manual reward (None) is ours and may run in the trainer's process.
    isolated = reward_code is not None and isolation_enabled()
    factories = [
        EnvFactory(
            scenario,
            reward_code,
            cell,
            eps,
            seed + i,
            algorithm,
            tuple(pool),
            rehearsal,
            tuple((env_config or {}).items()),
            cpu=cpus[i] if pin else None,
            isolate=isolated,
        )
        for i in range(n)
    ]
    if n == 1 and not isolated:
        vec = DummyVecEnv(factories)
    else:
        preload_forkserver()
        if isolated:
            from learningflow.reward import compile_reward

            compile_reward(reward_code)  # bad code fails here, with the checker's message, not in a child
        vec = (IsolatedSubprocVecEnv if isolated else SubprocVecEnv)(factories, start_method="forkserver")
    vec.seed(seed)
    return RaiseRewardErrors(vec)
