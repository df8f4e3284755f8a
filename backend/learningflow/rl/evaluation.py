"""The S/C/TO evaluation matrix: every scenario x density (motion random), deterministic policy.

Each cell runs in its own process; episode i of cell k resets with seed base + k*100000 + i, by default
(base = EVAL_SEED_BASE) far above the training seeds of ordinary runs (run seed + 1000 * stage).
"""

from __future__ import annotations

import io
import multiprocessing
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass, field
from pathlib import Path

from learningflow.rl.actions import ACTION_WRAPPERS
from learningflow.rl.checkpoint import read_checkpoint
from learningflow.rl.envs import preload_forkserver
from learningflow.rl.reference_policy import ConstantPolicy
from learningflow.sim.curriculum import DENSITIES, CurriculumCell
from learningflow.sim.outcomes import OUTCOMES
from learningflow.sim.scenarios import SCENARIOS, get_scenario

EVAL_SEED_BASE = 3_000_000_000
CELL_SEED_STRIDE = 100_000  # seeds between the first episodes of two cells (so at most this many episodes per cell)


@dataclass
class CellResult:
    scenario: str
    density: str
    episodes: int
    success: int
    collision: int
    timeout: int
    seconds: float

    def percent(self, outcome: str) -> float:
        return 100.0 * getattr(self, outcome) / self.episodes


@dataclass
class EvalMatrix:
    checkpoint: str
    algorithm: str
    episodes_per_cell: int
    cells: list[CellResult] = field(default_factory=list)
    seconds: float = 0.0

    def cell(self, scenario: str, density: str) -> CellResult:
        return next(c for c in self.cells if c.scenario == scenario and c.density == density)

    def to_dict(self) -> dict:
        return asdict(self)

    @property
    def episodes_per_second(self) -> float:
        return sum(c.episodes for c in self.cells) / self.seconds if self.seconds else 0.0


def cell_seed(scenario: str, density: str, base: int = EVAL_SEED_BASE) -> int:
    """First reset seed of a cell: fixed per (scenario, density, base), the same for every checkpoint."""
    k = list(SCENARIOS).index(scenario) * len(DENSITIES) + DENSITIES.index(density)
    return base + k * CELL_SEED_STRIDE


def seed_ranges(scenarios: list[str], episodes: int, base: int = EVAL_SEED_BASE) -> list[tuple[str, str, int, int]]:
    """(scenario, density, first seed, last seed) of every cell of a matrix over `scenarios`."""
    return [
        (s, d, first, first + episodes - 1)
        for s in SCENARIOS
        if s in scenarios
        for d in DENSITIES
        for first in [cell_seed(s, d, base)]
    ]


def _policy(checkpoint: str):
    """The policy a job names and the action wrapper its algorithm needs: a checkpoint file, or a constant action
    ('constant:3,2,0', `ConstantPolicy`, in the environment's own action space)."""
    constant = ConstantPolicy.from_job(checkpoint)
    if constant is not None:
        return constant, None
    from learningflow.rl.algorithms import ALGO_CLASSES

    ckpt = read_checkpoint(Path(checkpoint))
    model = ALGO_CLASSES[ckpt.state.algorithm].load(io.BytesIO(ckpt.model), device="cpu")
    return model, ACTION_WRAPPERS[ckpt.state.algorithm]


def evaluate_cell(
    checkpoint: str, scenario: str, density: str, episodes: int, seed: int, env_config: dict | None = None
) -> CellResult:
    """Run `episodes` deterministic-policy episodes of one cell and count the outcomes."""
    from learningflow.rl.torch_setup import configure_torch
    from learningflow.sim.scenarios import make_env

    configure_torch()
    start = time.monotonic()
    model, wrapper = _policy(checkpoint)
    env = make_env(scenario, cell=CurriculumCell(density=density, motion="random"), config=env_config)
    env = wrapper(env) if wrapper else env
    counts = dict.fromkeys(OUTCOMES, 0)
    for i in range(episodes):
        obs, _ = env.reset(seed=seed + i)
        while True:
            action, _ = model.predict(obs, deterministic=True)
            obs, _, terminated, truncated, info = env.step(action)
            if terminated or truncated:
                counts[info.get("outcome", "timeout")] += 1
                break
    env.close()
    return CellResult(scenario, density, episodes, **counts, seconds=time.monotonic() - start)


def matrix_jobs(
    checkpoint: Path,
    scenarios: list[str],
    densities: list[str] | None,
    episodes: int,
    env_config: dict | None = None,
    seed_base: int = EVAL_SEED_BASE,
) -> list[dict]:
    """The cells of a matrix as `evaluate_cell` keyword arguments (one task each, e.g. a Celery group)."""
    if episodes < 1:
        raise ValueError(f"episodes per cell must be at least 1, got {episodes}")
    jobs = [(s, d) for s in scenarios for d in list(densities or DENSITIES)]
    for s, d in jobs:
        get_scenario(s)
        CurriculumCell(density=d, motion="random")  # unknown names fail with the valid ones
    return [
        {
            "checkpoint": str(checkpoint),
            "scenario": s,
            "density": d,
            "episodes": episodes,
            "seed": cell_seed(s, d, seed_base),
            "env_config": env_config,
        }
        for s, d in jobs
    ]


def evaluate_matrix(
    checkpoint: Path | str,
    scenarios: list[str],
    densities: list[str] | None = None,
    episodes: int = 100,
    processes: int | None = None,
    env_config: dict | None = None,
) -> EvalMatrix:
    """Every scenario x density cell in local processes (up to `processes` at a time); `checkpoint` a file, or
    'constant:W,S,L' for a constant action."""
    constant = ConstantPolicy.from_job(str(checkpoint))  # a bad action or file fails here, before any process
    algorithm = constant.label if constant else read_checkpoint(Path(checkpoint)).state.algorithm
    jobs = matrix_jobs(checkpoint, scenarios, densities, episodes, env_config)
    start = time.monotonic()
    cells = run_jobs_here(jobs, processes)
    return EvalMatrix(str(checkpoint), algorithm, episodes, cells, time.monotonic() - start)


def run_jobs_here(
    jobs: list[dict], processes: int | None = None, progress: Callable[[int, int], None] | None = None
) -> list[CellResult]:
    """`evaluate_cell` jobs in local processes (up to `processes` at a time), results in job order; `progress`
    hears (jobs done, jobs) as they finish."""
    if not jobs:
        return []
    preload_forkserver()
    ctx = multiprocessing.get_context("forkserver")
    with ProcessPoolExecutor(max_workers=min(processes or len(jobs), len(jobs)), mp_context=ctx) as pool:
        futures = [pool.submit(evaluate_cell, **job) for job in jobs]
        for done, _ in enumerate(as_completed(futures), 1):
            if progress:
                progress(done, len(jobs))
        return [f.result() for f in futures]
