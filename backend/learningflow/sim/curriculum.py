"""The two-layer curriculum set of the paper: traffic density x motion mode of surrounding vehicles."""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import Literal

from pydantic import BaseModel, ConfigDict

Density = Literal["empty", "low", "medium", "high"]
MotionMode = Literal["defensive", "normal", "aggressive", "random"]

DENSITIES: tuple[str, ...] = ("empty", "low", "medium", "high")
MOTION_MODES: tuple[str, ...] = ("defensive", "normal", "aggressive", "random")


@dataclass(frozen=True)
class DrivingStyle:
    """IDM/MOBIL parameters of one driving style (units in comments)."""

    time_wanted: float  # s, desired time headway
    distance_wanted: float  # m, jam distance
    acc_max: float  # m/s^2, maximum acceleration
    comfort_acc_min: float  # m/s^2, desired deceleration (negative)
    politeness: float  # MOBIL politeness factor in [0, 1]
    lane_change_min_acc_gain: float  # m/s^2, MOBIL incentive threshold


DRIVING_STYLES: dict[str, DrivingStyle] = {
    "defensive": DrivingStyle(2.0, 8.0, 4.0, -3.0, 0.5, 0.4),
    "normal": DrivingStyle(1.5, 10.0, 6.0, -5.0, 0.0, 0.2),  # highway-env IDMVehicle defaults
    "aggressive": DrivingStyle(0.8, 3.0, 8.0, -6.0, 0.0, 0.05),
}


class CurriculumCell(BaseModel):
    """One cell of the curriculum set; unknown keys or values fail with the valid choices."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    density: Density = "empty"
    motion: MotionMode = "normal"

    @property
    def key(self) -> str:
        return f"{self.density}/{self.motion}"

    @classmethod
    def parse_key(cls, key: str) -> CurriculumCell:
        """Parse 'density/motion'; the error lists every valid key."""
        density, _, motion = key.partition("/")
        try:
            return cls(density=density, motion=motion or "normal")
        except ValueError as exc:
            raise ValueError(f"unknown curriculum cell {key!r}; valid cells: {', '.join(all_cell_keys())}") from exc


def all_cells() -> list[CurriculumCell]:
    """Every cell, easiest first (density-major)."""
    return [CurriculumCell(density=d, motion=m) for d, m in itertools.product(DENSITIES, MOTION_MODES)]


def all_cell_keys() -> list[str]:
    return [c.key for c in all_cells()]


def difficulty(cell: CurriculumCell) -> int:
    """Rank of a cell in the easy-to-hard order used by the curriculum principles."""
    return all_cell_keys().index(cell.key)


# Surrounding vehicles per density (paper IV-A): merging counts the two main lanes nearest the
# ramp, overtaking counts the vehicles ahead of the ego vehicle.
VEHICLE_COUNTS: dict[str, dict[str, int]] = {
    "merging": {"empty": 0, "low": 2, "medium": 4, "high": 8},
    "overtaking": {"empty": 0, "low": 1, "medium": 2, "high": 3},
    # candidate harder settings for the paper-difficulty calibration (docs/results.md)
    "merging_hard": {"empty": 0, "low": 3, "medium": 6, "high": 9},
    "overtaking_hard": {"empty": 0, "low": 2, "medium": 3, "high": 5},
}

_WHERE = {
    "merging": "on the two main-road lanes nearest the on-ramp",
    "overtaking": "ahead of the ego vehicle on the multi-lane road",
    "merging_hard": "on the two main-road lanes nearest the on-ramp",
    "overtaking_hard": "ahead of the ego vehicle on the multi-lane road",
}

_MOTION_WORDS = {
    "defensive": "defensive drivers (long headway, gentle braking, polite lane changes)",
    "normal": "normal drivers (highway-env's default IDM/MOBIL behaviour)",
    "aggressive": "aggressive drivers (short headway, hard acceleration, eager lane changes)",
    "random": "a random mix of defensive, normal and aggressive drivers",
}


def describe_curriculum_set(scenario: str) -> str:
    """The curriculum set in words, for the agents' prompts (density x motion mode)."""
    if scenario not in VEHICLE_COUNTS:
        raise ValueError(f"unknown scenario {scenario!r}; valid scenarios: {', '.join(VEHICLE_COUNTS)}")
    counts = VEHICLE_COUNTS[scenario]
    lines = [f"Traffic density (surrounding vehicles {_WHERE[scenario]}):"]
    lines += [f"- {d}: {counts[d]} vehicle(s)" for d in DENSITIES]
    lines.append("Motion mode (driving style of the surrounding vehicles):")
    lines += [f"- {m}: {_MOTION_WORDS[m]}" for m in MOTION_MODES]
    lines.append(
        "A cell is written 'density/motion', e.g. 'low/normal'; "
        f"{len(DENSITIES) * len(MOTION_MODES)} cells, easiest first: " + ", ".join(all_cell_keys()) + "."
    )
    return "\n".join(lines)
