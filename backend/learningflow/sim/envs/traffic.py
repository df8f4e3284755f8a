"""Surrounding traffic: legal random placements and IDM/MOBIL driving styles per vehicle."""

from __future__ import annotations

import numpy as np
from highway_env.road.lane import AbstractLane
from highway_env.road.road import Road
from highway_env.vehicle.behavior import IDMVehicle

from learningflow.sim.curriculum import DRIVING_STYLES, MOTION_MODES, CurriculumCell

STYLES: tuple[str, ...] = tuple(m for m in MOTION_MODES if m != "random")


def sample_positions(rng: np.random.Generator, n: int, lo: float, hi: float, min_gap: float) -> np.ndarray:
    """n sorted positions in [lo, hi], consecutive ones at least `min_gap` apart.

    Uniform over the legal configurations: draw n points in [lo, hi - (n-1) gap], sort, then
    shift the i-th by i * gap (no rejection loop, always terminates).
    """
    span = hi - lo - (n - 1) * min_gap
    if n and span < 0:
        raise ValueError(f"{n} vehicles with gaps of {min_gap} m do not fit in [{lo}, {hi}]")
    return np.sort(rng.uniform(lo, lo + span, size=n)) + min_gap * np.arange(n)


def style_for(cell: CurriculumCell, rng: np.random.Generator) -> str:
    """The style of one vehicle: the cell's motion mode, or a random one in 'random' mode."""
    return STYLES[int(rng.integers(len(STYLES)))] if cell.motion == "random" else cell.motion


def apply_style(vehicle: IDMVehicle, style: str) -> None:
    """Set the IDM/MOBIL parameters of one vehicle (instance attributes shadow the class)."""
    s = DRIVING_STYLES[style]
    vehicle.TIME_WANTED = s.time_wanted
    vehicle.DISTANCE_WANTED = s.distance_wanted
    vehicle.ACC_MAX = s.acc_max
    vehicle.COMFORT_ACC_MIN = s.comfort_acc_min
    vehicle.POLITENESS = s.politeness
    vehicle.LANE_CHANGE_MIN_ACC_GAIN = s.lane_change_min_acc_gain
    vehicle.style = style


def spawn(
    road: Road,
    lane: AbstractLane,
    s: float,
    speed: float,
    style: str,
    cls: type[IDMVehicle] = IDMVehicle,
    overrides: dict | None = None,
) -> IDMVehicle:
    """An IDM vehicle (of class `cls`) on `lane` at arc length s, cruising at `speed`; `overrides` after its style."""
    v = cls(road, lane.position(s, 0.0), lane.heading_at(s), speed, target_speed=speed)
    apply_style(v, style)
    for name, value in (overrides or {}).items():
        setattr(v, name, value)
    road.vehicles.append(v)
    return v
