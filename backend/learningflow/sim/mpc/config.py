"""Typed MPC configuration: horizon, weights, bounds and solver choice (unknown keys fail)."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

SolverName = Literal["sqp", "ipopt"]
SOLVERS: tuple[str, ...] = ("sqp", "ipopt")


class MPCWeights(BaseModel):
    """Least-squares weights of the tracking cost (each multiplies a squared residual)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    position: float = Field(1.0, ge=0)  # 1/m^2, distance to the reference point
    heading: float = Field(4.0, ge=0)  # 1/rad^2, heading error
    speed: float = Field(0.5, ge=0)  # s^2/m^2, speed error
    acceleration: float = Field(0.05, ge=0)  # s^4/m^2, control effort
    steering: float = Field(1.0, ge=0)  # 1/rad^2, control effort
    d_acceleration: float = Field(0.2, ge=0)  # per step change of acceleration (comfort)
    d_steering: float = Field(20.0, ge=0)  # per step change of steering (comfort)


class MPCBounds(BaseModel):
    """Box bounds on controls, their rates and the predicted speed."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    acc_min: float = -6.0  # m/s^2, hardest braking
    acc_max: float = 4.0  # m/s^2
    steer_max: float = Field(0.5, gt=0)  # rad, |delta| bound
    jerk_max: float = Field(15.0, gt=0)  # m/s^3, |da/dt| bound
    steer_rate_max: float = Field(1.5, gt=0)  # rad/s, |d delta/dt| bound
    speed_min: float = -0.5  # m/s, small margin below standstill
    speed_max: float = 40.0  # m/s, highway_env Vehicle.MAX_SPEED


class MPCConfig(BaseModel):
    """One MPC: horizon of `horizon` steps of `dt` seconds, solved by `solver`."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    horizon: int = Field(10, ge=2, le=60)  # steps
    dt: float = Field(0.1, gt=0, le=1.0)  # s, prediction step
    solver: SolverName = "sqp"
    weights: MPCWeights = MPCWeights()
    bounds: MPCBounds = MPCBounds()
    max_iter: int = Field(30, ge=1)  # solver iterations before a solve counts as failed
    # Compile the NLP functions with CasADi's jit when a C compiler is present. None = auto:
    # IPOPT only (measured ~20% faster at horizon 10, no change at 4; the SQP's time is in
    # the solver itself, jit changed nothing, and the build briefly changes the process cwd).
    jit: bool | None = None
    brake_decel: float = Field(4.0, gt=0)  # m/s^2, deceleration of the safe fallback command
