"""One record per finished episode, streamed to a sink in batches by an SB3 callback."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

from stable_baselines3.common.callbacks import BaseCallback


@dataclass
class EpisodeRecord:
    index: int  # episode number within the run
    outcome: str
    ret: float
    components: dict[str, float]  # per-component sums over the episode
    length: int
    cell: str
    eps_pick: bool
    timestep: int
    wall_time: float  # s since the stage started


EpisodeSink = Callable[[list[EpisodeRecord]], None]


class StageCallback(BaseCallback):
    """Records finished episodes and stops training (returns False) at the stage boundary."""

    def __init__(self, episodes: int, first_index: int, sink: EpisodeSink, batch: int = 10, flush_s: float = 1.0):
        super().__init__()
        self.target = episodes
        self.next_index = first_index
        self.sink = sink
        self.batch_size = batch
        self.flush_s = flush_s
        self.done = 0
        self._pending: list[EpisodeRecord] = []
        self._last_flush = time.monotonic()
        self._start = time.monotonic()

    def _on_training_start(self) -> None:
        n = self.training_env.num_envs
        self._returns = [0.0] * n
        self._lengths = [0] * n
        self._components: list[dict[str, float]] = [{} for _ in range(n)]

    def _on_step(self) -> bool:
        for i, (info, reward, done) in enumerate(
            zip(self.locals["infos"], self.locals["rewards"], self.locals["dones"], strict=True)
        ):
            self._returns[i] += float(reward)
            self._lengths[i] += 1
            for name, value in info.get("reward_components", {}).items():
                self._components[i][name] = self._components[i].get(name, 0.0) + float(value)
            if done and self.done < self.target:
                self._pending.append(
                    EpisodeRecord(
                        index=self.next_index,
                        outcome=info.get("outcome", "timeout"),
                        ret=self._returns[i],
                        components=self._components[i],
                        length=self._lengths[i],
                        cell=info.get("cell", ""),
                        eps_pick=bool(info.get("eps_pick", False)),
                        timestep=int(self.num_timesteps),
                        wall_time=time.monotonic() - self._start,
                    )
                )
                self.next_index += 1
                self.done += 1
            if done:
                self._returns[i], self._lengths[i], self._components[i] = 0.0, 0, {}
        if len(self._pending) >= self.batch_size or time.monotonic() - self._last_flush > self.flush_s:
            self.flush()
        return self.done < self.target

    def flush(self) -> None:
        if self._pending:
            self.sink(self._pending)
            self._pending = []
        self._last_flush = time.monotonic()

    def _on_training_end(self) -> None:
        self.flush()
