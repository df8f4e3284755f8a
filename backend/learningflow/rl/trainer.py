"""Train one stage: load the last checkpoint, train N episodes, save atomically, return.

The learner side (weights, optimizer, replay buffer, RNG states, counters, eps) continues from
the checkpoint; the environments are rebuilt and seeded from the stage seed, so a stage rerun
in a fresh process reproduces it exactly (single env, CPU).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path

from learningflow.rl.algorithms import ALGO_CLASSES, build_model
from learningflow.rl.checkpoint import CheckpointError, TrainState, load_model, read_checkpoint, save_checkpoint
from learningflow.rl.curriculum import Rehearsal
from learningflow.rl.envs import build_vec_env
from learningflow.rl.provenance import numerics_environment
from learningflow.rl.recording import EpisodeSink, StageCallback
from learningflow.rl.settings import AlgoSettings
from learningflow.rl.torch_setup import configure_torch
from learningflow.sim.scenarios import SCENARIOS

__all__ = ["CheckpointError", "StageResult", "StageSpec", "train_stage"]


@dataclass
class StageSpec:
    scenario: str
    reward_code: str | None  # None: the scenario's manual reward
    cell: str  # approved curriculum cell 'density/motion'
    episodes: int
    first_episode: int
    eps: float
    seed: int
    checkpoint_in: Path | None  # None: a fresh policy
    checkpoint_out: Path
    algo: AlgoSettings | None = None  # None: the checkpoint's learner, or the paper's PPO for a fresh policy
    n_envs: int | None = None  # None: one env process per core
    pool: tuple[str, ...] = ()  # cells of the random eps pick (empty: the whole curriculum set)
    rehearsal: Rehearsal | None = None  # cells replayed beside `cell` (None: none)
    env_config: dict | None = None  # ScenarioConfig overrides, e.g. {"low_level": "highway"}
    deterministic: bool = True  # torch deterministic algorithms


@dataclass
class StageResult:
    episodes: int
    timesteps: int
    checkpoint: Path
    sha256: str
    state: TrainState | None = None


def _timestep_bound(spec: StageSpec, n_envs: int) -> int:
    """Upper bound on the stage's timesteps; the callback stops at the episode count first."""
    max_steps = SCENARIOS[spec.scenario].max_steps if spec.scenario in SCENARIOS else 1000
    return 2 * (spec.episodes + n_envs) * max_steps + 10_000


def train_stage(spec: StageSpec, sink: EpisodeSink) -> StageResult:
    """One stage of training under one reward program and one approved curriculum cell."""
    if spec.episodes < 1:
        raise ValueError(f"a stage needs at least one episode, got {spec.episodes}")
    configure_torch(deterministic=spec.deterministic)
    prior = read_checkpoint(spec.checkpoint_in) if spec.checkpoint_in is not None else None
    settings = spec.algo or AlgoSettings()
    algorithm = prior.state.algorithm if prior else settings.algorithm
    if prior and spec.algo is not None and algorithm != spec.algo.algorithm:
        raise CheckpointError(
            f"checkpoint {spec.checkpoint_in} holds a {algorithm} policy, this stage asks for {spec.algo.algorithm}"
        )
    env = build_vec_env(
        spec.scenario,
        reward_code=spec.reward_code,
        cell=spec.cell,
        eps=spec.eps,
        seed=spec.seed,
        algorithm=algorithm,
        n_envs=spec.n_envs,
        pool=spec.pool,
        rehearsal=spec.rehearsal,
        env_config=spec.env_config,
    )
    try:
        if prior:
            model = load_model(prior, ALGO_CLASSES[algorithm], env, spec.checkpoint_in)
            base = prior.state
        else:
            model = build_model(settings, env, spec.seed)
            base = TrainState(algorithm=algorithm, scenario=spec.scenario, settings=settings.model_dump(mode="json"))
        model._last_obs = None  # the envs are new: SB3 resets (and seeds) them when learning starts
        callback = StageCallback(spec.episodes, spec.first_episode, sink)
        model.learn(
            total_timesteps=_timestep_bound(spec, env.num_envs),
            callback=callback,
            reset_num_timesteps=False,
            progress_bar=False,
        )
        state = TrainState(
            **{
                **asdict(base),
                "scenario": spec.scenario,
                "episodes": base.episodes + callback.done,
                "timesteps": int(model.num_timesteps),
                "stages": base.stages + 1,
                "eps": spec.eps,
                "environment": numerics_environment(),
            }
        )
        sha = save_checkpoint(model, state, spec.checkpoint_out)
    finally:
        env.close()
    return StageResult(
        episodes=callback.done, timesteps=state.timesteps, checkpoint=spec.checkpoint_out, sha256=sha, state=state
    )
