"""The pruned road must reproduce highway-env's stock road exactly (same trajectories)."""

from __future__ import annotations

import numpy as np
import pytest
from learningflow.sim.envs.fastidm import FastIDMVehicle
from learningflow.sim.envs.fastroad import FastRoad, FastRoadNetwork
from learningflow.sim.scenarios import make_unwrapped


def trace(scenario: str, fast: bool, seed: int, steps: int, cell: str):
    env = make_unwrapped(scenario, cell=cell, config={"fast_road": fast, "low_level": "highway"})
    env.reset(seed=seed)
    assert isinstance(env.road, FastRoad) == fast
    assert all(isinstance(v, FastIDMVehicle) == fast for v in env.road.vehicles[1:])
    rng = np.random.default_rng(seed)
    rows = []
    for _ in range(steps):
        _, _, term, trunc, _ = env.step(rng.integers([5, 5, 3]))
        rows.append([(*v.position, v.heading, v.speed, v.crashed, hash(v.lane_index)) for v in env.road.vehicles])
        if term or trunc:
            break
    return rows


@pytest.mark.parametrize(
    "scenario,cell", [("merging", "high/aggressive"), ("merging", "high/random"), ("overtaking", "high/aggressive")]
)
def test_fast_road_trajectories_identical_to_stock(scenario, cell):
    for seed in range(2):
        stock = trace(scenario, False, seed, 20, cell)
        fast = trace(scenario, True, seed, 20, cell)
        assert fast == stock  # bit-identical positions, headings, speeds, crashes, lanes


def test_closest_lane_matches_stock_everywhere():
    env = make_unwrapped("merging", config={"fast_road": False})
    stock = env.road.network
    fast = FastRoadNetwork.from_network(stock)
    rng = np.random.default_rng(0)
    for _ in range(1500):
        p = rng.uniform([-20, -8], [480, 22])
        h = rng.choice([None, float(rng.uniform(-np.pi, np.pi))])
        assert fast.get_closest_lane_index(p, h) == stock.get_closest_lane_index(p, h)
