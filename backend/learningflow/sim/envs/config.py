"""Typed scenario configuration; unknown keys or values fail with the valid choices listed."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from learningflow.sim.mpc.config import MPCConfig

LowLevel = Literal["mpc", "highway"]
LOW_LEVELS: tuple[str, ...] = ("mpc", "highway")


class ScenarioConfig(BaseModel):
    """Settings shared by the paper scenarios (units in comments); per-scenario defaults differ."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    simulation_frequency: int = Field(15, ge=1, le=100)  # Hz, plant integration rate
    policy_frequency: int = Field(1, ge=1, le=100)  # Hz, decisions per second
    max_steps: int = Field(30, ge=1)  # policy steps before a timeout
    speed_limit: float = Field(25.0, gt=0)  # m/s, v_limit of the reference-speed sub-action
    n_obs: int = Field(6, ge=1, le=32)  # N_obs, surrounding vehicles in the observation
    perception_distance: float = Field(150.0, gt=0)  # m, farther vehicles are not observed
    waypoint_spacing: float = Field(10.0, gt=0)  # m, between the reference waypoints
    low_level: LowLevel = "mpc"  # "highway" = highway-env's own P controllers (benchmark)
    mpc: MPCConfig = MPCConfig(horizon=4)  # 1.33 s ahead; its dt is replaced, see mpc_substeps
    # Sub-steps per MPC interval: the MPC's dt is mpc_substeps / simulation_frequency and its
    # first control is held over that interval (the zero-order hold its model assumes), so
    # the plan is applied sub-step by sub-step, never one control for a whole policy period.
    mpc_substeps: int = Field(5, ge=1, le=15)
    comfort_acc: float = Field(3.0, gt=0)  # m/s^2, slope of the reference speed profile
    fast_road: bool = True  # faster Road/RoadNetwork/IDM subclasses, results same as stock


def _merge_checked(cls: type[BaseModel], data: dict, defaults: BaseModel | None, where: str) -> dict:
    """Check keys against `cls` (recursively) and lay nested dicts over nested defaults."""
    unknown = sorted(set(data) - set(cls.model_fields))
    if unknown:
        raise ValueError(
            f"unknown config key(s) {', '.join(where + k for k in unknown)}; "
            f"valid keys{' of ' + where[:-1] if where else ''}: "
            f"{', '.join(cls.model_fields)}"
        )
    out = dict(data)
    for name, value in data.items():
        default = getattr(defaults, name, None) if defaults is not None else cls.model_fields[name].default
        if isinstance(value, dict) and isinstance(default, BaseModel):
            out[name] = {**default.model_dump(), **_merge_checked(type(default), value, default, f"{where}{name}.")}
    return out


def validate_config(cls: type[BaseModel], overrides: dict | None, base: dict | None = None):
    """Build a config; an unknown key (also nested, e.g. mpc.solvr) fails listing valid keys."""
    data = _merge_checked(cls, {**(base or {}), **(overrides or {})}, None, "")
    try:
        return cls.model_validate(data)
    except ValidationError as exc:  # pydantic lists the allowed literals already
        raise ValueError(f"invalid {cls.__name__}: {exc}") from exc


def mpc_config_for(cfg: ScenarioConfig) -> MPCConfig:
    """The scenario's MPC settings with dt tied to the simulation step."""
    return cfg.mpc.model_copy(update={"dt": cfg.mpc_substeps / cfg.simulation_frequency})
