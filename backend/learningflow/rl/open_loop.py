"""The open-loop reference of a scenario: the constant action with the best success on validation seeds.

Chosen away from the evaluation seeds (those of `rl.selection`), so its evaluation matrix is not a lucky pick among
75; a learned policy below it in a cell has not learned to react to traffic there (docs/results.md, session 18).
"""

from __future__ import annotations

import os
from collections.abc import Callable

from learningflow.rl.evaluation import matrix_jobs, run_jobs_here
from learningflow.rl.reference_policy import ConstantPolicy
from learningflow.rl.selection import VALIDATION_SEED_BASE


def rank_constants(
    scenario: str,
    densities: list[str] | None = None,
    episodes: int = 10,
    seed_base: int = VALIDATION_SEED_BASE,
    processes: int | None = None,
    env_config: dict | None = None,
    progress: Callable[[int, int], None] | None = None,
    actions: list[ConstantPolicy] | None = None,
) -> list[tuple[ConstantPolicy, float]]:
    """Every constant action (or `actions`) with its success % over the densities (`episodes` each), best first;
    ties keep the given order, so the choice is reproducible. `processes` None: one per core."""
    actions = actions or ConstantPolicy.every()
    jobs = [
        job for a in actions for job in matrix_jobs(a.job_name, [scenario], densities, episodes, env_config, seed_base)
    ]
    cells = run_jobs_here(jobs, processes or os.cpu_count(), progress)  # 75+ jobs: one process per core
    per_action = len(jobs) // len(actions)
    groups = [cells[i : i + per_action] for i in range(0, len(cells), per_action)]
    success = [100.0 * sum(c.success for c in g) / sum(c.episodes for c in g) for g in groups]
    return sorted(zip(actions, success, strict=True), key=lambda pair: -pair[1])  # sorted is stable
