"""Epsilon-greedy curriculum: schedule, random-pick rate (statistical, fixed seed), pick recorded."""

from __future__ import annotations

import collections

import gymnasium as gym
import numpy as np
import pytest
from learningflow.rl.curriculum import EpsGreedyCurriculum, Rehearsal, eps_at, target_mix
from learningflow.rl.settings import EpsSchedule
from learningflow.sim.curriculum import CurriculumCell, all_cells
from learningflow.sim.scenarios import make_env


class CellEcho(gym.Env):
    """Minimal env that reports the cell it was reset to (reset cost ~0, for 10^4 draws)."""

    observation_space = gym.spaces.Discrete(1)
    action_space = gym.spaces.Discrete(1)

    def reset(self, *, seed=None, options=None):
        return 0, {"cell": options["cell"].key}


def test_schedule_decays_to_floor():
    s = EpsSchedule(start=0.5, decay=0.5, floor=0.1)
    assert [s.at(i) for i in range(4)] == [0.5, 0.25, 0.125, 0.1]
    assert eps_at(0) == 0.3 and eps_at(100) == 0.05


@pytest.mark.parametrize("eps", [0.0, 0.1, 0.3, 1.0])
def test_random_pick_rate_matches_eps(eps):
    approved = CurriculumCell(density="low", motion="normal")
    env = EpsGreedyCurriculum(CellEcho(), approved, eps, seed=123)
    n = 10_000
    picks, cells = 0, collections.Counter()
    for _ in range(n):
        _, info = env.reset()
        picks += info["eps_pick"]
        if info["eps_pick"]:
            cells[info["cell"]] += 1
        else:
            assert info["cell"] == approved.key
    sd = np.sqrt(n * eps * (1 - eps))
    assert abs(picks - n * eps) <= 4 * sd + 1e-9
    if eps == 1.0:  # random picks are uniform over the 16 cells (chi-square, 15 dof, p~0.001 -> 37.7)
        expected = n / len(all_cells())
        assert set(cells) == {c.key for c in all_cells()}
        assert sum((v - expected) ** 2 / expected for v in cells.values()) < 37.7


def test_pool_restricts_random_picks_to_target_mix():
    env = EpsGreedyCurriculum(CellEcho(), CurriculumCell(), 1.0, seed=0, pool=target_mix())
    keys = {env.reset()[1]["cell"] for _ in range(200)}
    assert keys == {"empty/random", "low/random", "medium/random", "high/random"}


def test_applied_on_reset_without_rebuild():
    base = make_env("overtaking", config={"low_level": "highway"})
    env = EpsGreedyCurriculum(base, CurriculumCell(density="high", motion="normal"), 0.0, seed=0)
    inner = env.unwrapped
    env.reset(seed=0)
    assert env.unwrapped is inner and inner.cell.key == "high/normal"
    assert inner.vehicle_count == 3


def test_eps_out_of_range_is_refused():
    with pytest.raises(ValueError, match="eps must be in"):
        EpsGreedyCurriculum(CellEcho(), CurriculumCell(), 1.5, seed=0)


def test_rehearsal_replays_its_share_of_the_non_eps_episodes():
    approved = CurriculumCell(density="low", motion="normal")
    rehearsed = Rehearsal(cells=("high/random", "medium/random"), share=0.3)
    env = EpsGreedyCurriculum(CellEcho(), approved, 0.2, seed=7, rehearsal=rehearsed)
    n = 10_000
    counts = collections.Counter()
    for _ in range(n):
        _, info = env.reset()
        counts["eps" if info["eps_pick"] else info["cell"]] += 1
    replayed = counts["high/random"] + counts["medium/random"]
    expected = n * 0.8 * 0.3  # 30% of the 80% not picked by eps
    assert abs(replayed - expected) <= 4 * np.sqrt(n * 0.24 * 0.76)
    assert abs(counts["high/random"] - counts["medium/random"]) <= 4 * np.sqrt(replayed / 2)  # uniform over the cells
    assert abs(counts["eps"] - n * 0.2) <= 4 * np.sqrt(n * 0.16)  # eps unchanged


def test_rehearsal_weights_split_the_replayed_episodes_in_proportion():
    approved = CurriculumCell(density="low", motion="normal")
    rehearsed = Rehearsal(cells=("high/random", "medium/random", "empty/random"), share=0.5, weights=(3.0, 1.0, 0.5))
    assert rehearsed.probabilities() == pytest.approx((3 / 4.5, 1 / 4.5, 0.5 / 4.5))
    env = EpsGreedyCurriculum(CellEcho(), approved, 0.0, seed=3, rehearsal=rehearsed)
    n = 12_000
    counts = collections.Counter(env.reset()[1]["cell"] for _ in range(n))
    replayed = n - counts["low/normal"]
    assert abs(replayed - n / 2) <= 4 * np.sqrt(n / 4)  # the share is unchanged by the weights
    for cell, p in zip(rehearsed.cells, rehearsed.probabilities(), strict=True):
        assert abs(counts[cell] - replayed * p) <= 4 * np.sqrt(replayed * p * (1 - p)), cell


def test_no_rehearsal_draws_exactly_as_plain_eps_greedy():
    """Runs without a rehearsal keep their cell sequence (and so their trajectories) bit for bit."""
    approved = CurriculumCell(density="low", motion="normal")
    plain = EpsGreedyCurriculum(CellEcho(), approved, 0.3, seed=11)
    zero = EpsGreedyCurriculum(CellEcho(), approved, 0.3, seed=11, rehearsal=Rehearsal(cells=("high/random",)))
    assert [plain.reset()[1]["cell"] for _ in range(500)] == [zero.reset()[1]["cell"] for _ in range(500)]


def test_a_bad_rehearsal_is_refused_with_what_to_fix():
    with pytest.raises(ValueError, match="less than or equal to 0.5"):
        Rehearsal(cells=("low/normal",), share=0.7)
    with pytest.raises(ValueError, match="one number per cell: 2 cells, 1 weights"):
        Rehearsal(cells=("low/normal", "high/random"), share=0.2, weights=(1.0,))
    with pytest.raises(ValueError, match="weights must be positive numbers; got -1.0, nan"):
        Rehearsal(cells=("low/normal", "high/random", "empty/random"), share=0.2, weights=(1.0, -1.0, float("nan")))
    with pytest.raises(ValueError, match="needs at least one cell"):
        Rehearsal(share=0.2)
    with pytest.raises(ValueError, match="repeated: low/normal"):
        Rehearsal(cells=("low/normal", "low/normal"), share=0.2)
    assert Rehearsal(cells=("low/normal",), share=0.2).without("low/normal") == Rehearsal()
    weighted = Rehearsal(cells=("low/normal", "high/random"), share=0.2, weights=(0.5, 2.0))
    assert weighted.without("low/normal") == Rehearsal(cells=("high/random",), share=0.2, weights=(2.0,))
