"""Rank K reward candidates by a short evaluation: a few PPO episodes each, scored on the task.

Each candidate trains a copy of the current policy (the run's checkpoint is never touched) for
the same few episodes on the chosen cell with the same seed; the score is success rate minus
collision rate, a task fitness that does not depend on each reward's own scale (as in Eureka).
With `keep_dir`, each candidate's trained copy is kept there, so a reviewer can replay and compare
the candidates' behaviour (a preference between them ranks ahead of the score).
"""

from __future__ import annotations

import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from learningflow.rl.recording import EpisodeRecord
from learningflow.sim.outcomes import OUTCOMES


@dataclass(frozen=True)
class ShortEvaluation:
    """A Ranker (see team.Ranker) over a fixed scenario, starting policy, budget and seed."""

    scenario: str
    checkpoint_in: Path | None
    episodes: int
    eps: float
    seed: int
    keep_dir: Path | None = None  # where each candidate's trained policy is kept (None: discarded)

    def __call__(self, codes: Sequence[str], cell: str) -> list[dict]:
        return [self.evaluate(code, cell) for code in codes]

    def evaluate(self, code: str, cell: str) -> dict:
        """Rates and score of one candidate; {"error": ..., "score": None} when its reward fails in training."""
        from learningflow.reward import RewardRuntimeError, code_hash
        from learningflow.rl.trainer import StageSpec, train_stage

        records: list[EpisodeRecord] = []
        with tempfile.TemporaryDirectory(prefix="lf-rank-") as tmp:
            out = (self.keep_dir or Path(tmp)) / f"candidate-{code_hash(code)[:16]}.zip"
            spec = StageSpec(
                scenario=self.scenario,
                reward_code=code,
                cell=cell,
                episodes=self.episodes,
                first_episode=0,
                eps=self.eps,
                seed=self.seed,
                checkpoint_in=self.checkpoint_in,
                checkpoint_out=out,
                n_envs=1,  # in-process: a few episodes do not pay for env processes
            )
            try:
                train_stage(spec, records.extend)
            except RewardRuntimeError as exc:  # the code's fault, unlike any other failure here
                return {"error": str(exc), "episodes": len(records), "score": None}
        n = max(len(records), 1)
        rates = {o: sum(r.outcome == o for r in records) / n for o in OUTCOMES}
        kept = {"checkpoint": str(out)} if self.keep_dir else {}
        return {**rates, "episodes": len(records), "score": round(rates["success"] - rates["collision"], 4), **kept}
