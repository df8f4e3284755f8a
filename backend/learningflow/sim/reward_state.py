"""The variables a reward program may read, defined once; the agents' listing is generated from it."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass, field


def _var(doc: str, unit: str = "") -> dict:
    return {"doc": doc, "unit": unit}


@dataclass(frozen=True)
class RewardState:
    """What `reward(state)` sees at one policy step; never the simulator itself."""

    speed: float = field(metadata=_var("ego speed", "m/s"))
    speed_limit: float = field(metadata=_var("speed limit of the road", "m/s"))
    heading_error: float = field(metadata=_var("ego heading minus lane heading", "rad"))
    distance_to_goal: float = field(metadata=_var("remaining distance to the target", "m"))
    progress: float = field(metadata=_var("distance gained towards the target this step", "m"))
    lane_index: int = field(metadata=_var("index of the ego lane, 0 = leftmost"))
    on_target_lane: bool = field(metadata=_var("ego is on the target lane (always true where any lane will do)"))
    lane_changed: bool = field(metadata=_var("ego changed lane during this step"))
    front_gap: float = field(metadata=_var("gap to the leading vehicle in the ego lane (inf if none)", "m"))
    rear_gap: float = field(metadata=_var("gap to the following vehicle in the ego lane (inf if none)", "m"))
    time_headway: float = field(metadata=_var("front_gap / speed (inf if no leader or standing)", "s"))
    nearest_distance: float = field(metadata=_var("distance to the nearest surrounding vehicle (inf if none)", "m"))
    n_vehicles: int = field(metadata=_var("number of surrounding vehicles"))
    step: int = field(metadata=_var("policy step within the episode, from 0"))
    max_steps: int = field(metadata=_var("policy steps before a timeout"))
    collided: bool = field(metadata=_var("the episode ends in a collision (or off road) at this step"))
    success: bool = field(metadata=_var("the episode ends at the target at this step"))
    timeout: bool = field(metadata=_var("the episode ends by timeout at this step"))
    density: str = field(metadata=_var("active curriculum traffic density: empty/low/medium/high"))
    motion: str = field(metadata=_var("active curriculum motion mode of surrounding vehicles"))
    lateral_offset: float = field(
        default=0.0, metadata=_var("signed offset of ego from the centre of its current lane", "m")
    )
    acceleration: float = field(
        default=0.0, metadata=_var("acceleration command applied at the end of this step", "m/s^2")
    )
    steering: float = field(default=0.0, metadata=_var("steering command applied at the end of this step", "rad"))
    target_speed: float = field(default=0.0, metadata=_var("reference speed chosen by the action this step", "m/s"))
    waypoint_distance: float = field(
        default=0.0, metadata=_var("distance from ego to the chosen waypoint along its path", "m")
    )
    lane_change_requested: int = field(
        default=0, metadata=_var("lane change asked by the action: -1 left, 0 keep, +1 right")
    )
    mpc_fallbacks: int = field(default=0, metadata=_var("MPC solves that failed this step (a safe brake was applied)"))

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)


def _type_name(f: dataclasses.Field) -> str:
    return f.type if isinstance(f.type, str) else f.type.__name__


def accessible_variables() -> list[dict]:
    """Name, type, unit and meaning of every field, in declaration order."""
    return [
        {"name": f.name, "type": _type_name(f), "unit": f.metadata["unit"], "doc": f.metadata["doc"]}
        for f in dataclasses.fields(RewardState)
    ]


def accessible_variables_listing() -> str:
    """The annotated listing shown to the reward agents (generated, never hand-written)."""
    lines = []
    for v in accessible_variables():
        unit = f" [{v['unit']}]" if v["unit"] else ""
        lines.append(f"- state.{v['name']} ({v['type']}){unit}: {v['doc']}")
    return "\n".join(lines)


RewardFn = Callable[[RewardState], tuple[float, dict[str, float]]]  # returns (total, named components)
