"""The batched traffic must reproduce highway-env's stock classes exactly, sub-step by sub-step.

Stock `Road` + `IDMVehicle` and our `FastRoad` + `FastIDMVehicle` are driven side by side from
the same seeds and the same random policy actions, over every density and motion mode of both
scenarios, and every vehicle's position, speed, heading, lane and crash flag is compared after
every simulation sub-step, together with each step's reward, termination and outcome. The
comparison is exact (==, not a tolerance): every vectorized expression is the stock one
applied row by row or the stock arithmetic compiled, and three tests pin the numerical facts that rests on.
"""

from __future__ import annotations

import numpy as np
import pytest
from highway_env.road.road import Road
from highway_env.vehicle.behavior import IDMVehicle
from learningflow.sim.curriculum import DENSITIES, MOTION_MODES
from learningflow.sim.envs.fastidm import FastIDMVehicle
from learningflow.sim.envs.fastroad import FastRoad, FastRoadNetwork
from learningflow.sim.envs.idm_batch import IDMBatch
from learningflow.sim.envs.numpy_dot import DOT_ORDER, dot2, fma
from learningflow.sim.scenarios import make_unwrapped
from numba import njit

STEPS_PER_CELL = 64  # x 16 cells = 1,024 policy steps (15,360 sub-steps) per scenario
CELLS = [f"{d}/{m}" for d in DENSITIES for m in MOTION_MODES]


def record(env, log: list) -> None:
    """Append every vehicle's state to `log` after each sub-step of `env.road`."""
    road = env.road
    step = road.step

    def stepped(dt):
        step(dt)
        log.append(
            [
                (*map(float, v.position), float(v.heading), float(v.speed), v.lane_index, v.crashed)
                for v in road.vehicles
            ]
        )

    road.step = stepped


class OwnAcceleration(FastIDMVehicle):
    """Overrides a method the batch reproduces (with the same body), so it must act on its own."""

    def acceleration(self, ego_vehicle, front_vehicle=None, rear_vehicle=None) -> float:
        return super().acceleration(ego_vehicle, front_vehicle, rear_vehicle)


def recast_every_other(env) -> None:
    """Make every second surrounding vehicle an `OwnAcceleration`: runs of batched vehicles between them."""
    for v in env.road.vehicles[2::2]:
        v.__class__ = OwnAcceleration


def drive(scenario: str, fast: bool, seed: int, cells=CELLS, recast=None) -> tuple[list, list]:
    """Sub-step states and per-step results over `cells`, STEPS_PER_CELL policy steps each."""
    env = make_unwrapped(scenario, config={"fast_road": fast, "low_level": "highway"})
    rng = np.random.default_rng(seed)
    states, results = [], []
    for c, cell in enumerate(cells):
        env.reset(seed=seed * 1000 + c, options={"cell": cell})
        assert (type(env.road) is FastRoad) == fast and (type(env.road) is Road) == (not fast)
        assert all(type(v) is (FastIDMVehicle if fast else IDMVehicle) for v in env.road.vehicles[1:])
        if recast:
            recast(env)
        record(env, states)
        episode = 0
        for _ in range(STEPS_PER_CELL):
            _, reward, terminated, truncated, info = env.step(rng.integers([5, 5, 3]))
            results.append((cell, reward, terminated, truncated, info.get("outcome"), info["reward_components"]))
            if terminated or truncated:
                episode += 1
                env.reset(seed=seed * 1000 + c + 100 * episode)
                if recast:
                    recast(env)
                record(env, states)
    return states, results


@pytest.fixture
def batch_calls(monkeypatch) -> dict:
    """Counts how the compiled IDM batch served `FastRoad.act`: batched runs, fallbacks, follow_road hand-backs."""
    calls = {"batched": 0, "fallback": 0, "follow_road": 0}
    act, follow = IDMBatch.act, FastIDMVehicle.follow_road

    def counted_act(self, run):
        done = act(self, run)
        calls["batched" if done else "fallback"] += 1
        return done

    def counted_follow(self):
        calls["follow_road"] += 1
        follow(self)

    monkeypatch.setattr(IDMBatch, "act", counted_act)
    monkeypatch.setattr(FastIDMVehicle, "follow_road", counted_follow)
    return calls


@pytest.mark.parametrize("scenario", ["merging", "overtaking"])
def test_traffic_identical_to_stock_every_substep(scenario, batch_calls):
    stock_states, stock_results = drive(scenario, fast=False, seed=5)
    batch_calls.update(batched=0, fallback=0, follow_road=0)
    fast_states, fast_results = drive(scenario, fast=True, seed=5)
    # The compiled batch decided every sub-step with traffic; on merging, routed vehicles crossing lane ends
    # were handed back to follow_road (overtaking's one road has no next lane to pick).
    assert batch_calls["fallback"] == 0 and batch_calls["batched"] > 0.7 * len(fast_states)
    assert (batch_calls["follow_road"] > 0) == (scenario == "merging")
    assert len(stock_states) == len(fast_states) == len(CELLS) * STEPS_PER_CELL * 15
    for k, (a, b) in enumerate(zip(stock_states, fast_states, strict=True)):
        assert a == b, f"sub-step {k} differs"
    assert fast_results == stock_results
    outcomes = {r[4] for r in stock_results}
    assert {"collision", "success"} <= outcomes  # the comparison covered crashes and goals
    crashes = sum(any(v[-1] for v in s) for s in stock_states)
    assert crashes > 0


@pytest.mark.parametrize("scenario", ["merging", "overtaking"])
def test_vehicles_acting_on_their_own_between_batched_ones_change_nothing(scenario, batch_calls):
    cells = ["high/random", "medium/aggressive", "high/defensive"]
    stock_states, stock_results = drive(scenario, fast=False, seed=9, cells=cells)
    fast_states, fast_results = drive(scenario, fast=True, seed=9, cells=cells, recast=recast_every_other)
    assert batch_calls["batched"] > len(fast_states)  # several runs per sub-step
    assert fast_states == stock_states
    assert fast_results == stock_results


def test_closest_lane_matches_stock_everywhere():
    env = make_unwrapped("merging", config={"fast_road": False})
    stock = env.road.network
    fast = FastRoadNetwork.from_network(stock)
    rng = np.random.default_rng(0)
    points = rng.uniform([-20, -8], [480, 22], size=(1500, 2))
    headings = rng.uniform(-np.pi, np.pi, size=1500)
    expected = [stock.get_closest_lane_index(p, h) for p, h in zip(points, headings, strict=True)]
    state = np.zeros((len(points), 3))
    state[:, :2], state[:, 2] = points, headings
    lanes = fast.indexed_lanes()
    assert [lanes[k][0] for k in fast.closest_rows(state)] == expected
    for p, h in zip(points[:300], headings[:300], strict=True):
        for heading in (None, float(h)):
            assert fast.get_closest_lane_index(p, heading) == stock.get_closest_lane_index(p, heading)


def test_vecdot_is_the_dot_of_lane_coordinates():
    """`np.vecdot` rows give the bits of `np.dot` on 2-vectors (which a plain a*b+c*d does not)."""
    rng = np.random.default_rng(1)
    delta, direction = rng.uniform(-300, 300, (5000, 2)), rng.uniform(-1, 1, (5000, 2))
    expected = np.array([np.dot(a, b) for a, b in zip(delta, direction, strict=True)])
    assert np.array_equal(np.vecdot(delta, direction), expected)
    assert np.array_equal(
        np.vecdot(delta[None], direction[:7, None]), [[np.dot(a, b) for a in delta] for b in direction[:7]]
    )


@njit
def _fused(x0, x1, y0, y1):
    return fma(x1, y1, x0 * y0)


@njit
def _wrap(x):
    return (x + np.pi) % (2 * np.pi) - np.pi


def test_compiled_arithmetic_has_numpys_bits():
    """The kernels' arithmetic: `dot2` is np.dot of 2-vectors on this machine (plain or fused, whichever numpy's BLAS
    does here), Python's float % and np.power(x, 2) give numpy's bits."""
    assert DOT_ORDER in ("plain", "fused")  # else the batch is off and the trajectory test's no-fallback check fails
    rng = np.random.default_rng(3)
    delta, direction = rng.uniform(-300, 300, (20000, 2)), rng.uniform(-1, 1, (20000, 2))
    assert all(dot2(a[0], a[1], b[0], b[1]) == np.dot(a, b) for a, b in zip(delta, direction, strict=True))
    # the two orders differ on these values, so the check above tells them apart
    pairs = zip(delta, direction, strict=True)
    assert any(a[0] * b[0] + a[1] * b[1] != _fused(a[0], a[1], b[0], b[1]) for a, b in pairs)
    angles = rng.uniform(-20, 20, 20000)
    assert np.array_equal([_wrap(a) for a in angles], (angles + np.pi) % (2 * np.pi) - np.pi)
    assert np.array_equal(np.power(delta, 2), delta * delta)


def test_ufuncs_on_arrays_equal_ufuncs_on_scalars():
    """The stock code calls numpy's ufuncs on scalars; on arrays they must give the same bits."""
    x = np.random.default_rng(2).uniform(-3, 3, 4000)
    for f in (np.sin, np.cos, np.tan, np.arctan, np.sqrt, np.abs):
        arg = np.abs(x) if f is np.sqrt else x
        assert np.array_equal(f(arg), [f(float(v)) for v in arg]), f.__name__
    assert np.array_equal(np.arcsin(x / 3), [np.arcsin(float(v) / 3) for v in x])
    assert np.array_equal(np.power(np.abs(x), 4.0), [np.power(abs(float(v)), 4.0) for v in x])
    assert np.array_equal(np.power(x, 2), [np.power(float(v), 2) for v in x])
