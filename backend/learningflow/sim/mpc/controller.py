"""The MPC controller: state + reference in, one (acceleration, steering) command out.

Holds the previous control (rate constraints, warm start) and counts solves, failures and solve
times. A failed or non-converged solve yields a safe command (brake, hold the reference heading)
that still respects the control and rate bounds.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from learningflow.sim.mpc.config import MPCConfig
from learningflow.sim.mpc.model import N_CONTROLS, rollout_np
from learningflow.sim.mpc.nlp import N_REF, pack_params
from learningflow.sim.mpc.solvers import MPCSolver, get_solver


@dataclass
class MPCStats:
    """Counters of one controller (reset with the episode or kept across, caller's choice)."""

    solves: int = 0
    fallbacks: int = 0
    solve_seconds: list[float] = field(default_factory=list)  # wall clock per solve
    solve_cpu_seconds: list[float] = field(default_factory=list)  # thread CPU time per solve

    @property
    def fallback_rate(self) -> float:
        return self.fallbacks / self.solves if self.solves else 0.0

    def summary_ms(self) -> dict[str, float]:
        """Mean / p50 / p99 solve time in ms (wall and CPU) and the fallback rate."""
        out = {"fallback_rate": self.fallback_rate}
        for prefix, samples in (("", self.solve_seconds), ("cpu_", self.solve_cpu_seconds)):
            t = np.asarray(samples) * 1e3 if samples else np.zeros(1)
            out.update(
                {
                    f"{prefix}mean_ms": float(t.mean()),
                    f"{prefix}p50_ms": float(np.percentile(t, 50)),
                    f"{prefix}p99_ms": float(np.percentile(t, 99)),
                }
            )
        return out


@dataclass(frozen=True)
class MPCCommand:
    """The command to apply now, the whole plan and whether it came from a converged solve."""

    acceleration: float  # m/s^2
    steering: float  # rad
    plan: np.ndarray  # (N, 2) controls
    cost: float
    ok: bool


class MPCController:
    """Track a reference (N x [x, y, psi, v]) from a state [x, y, psi, v]."""

    def __init__(self, config: MPCConfig | None = None, *, solver: MPCSolver | None = None):
        self.config = config or MPCConfig()
        self.solver = solver or get_solver(self.config)
        self.stats = MPCStats()
        self.reset()

    @property
    def horizon(self) -> int:
        return self.config.horizon

    def reset(self, u_prev: tuple[float, float] = (0.0, 0.0)) -> None:
        """Forget the last control and the warm start (new episode)."""
        self.u_prev = np.asarray(u_prev, dtype=float)
        self._w0 = np.tile(self.u_prev, self.horizon)

    def step(self, state: np.ndarray, reference: np.ndarray) -> MPCCommand:
        """Solve once and return the first control of the plan (or the safe command)."""
        reference = np.asarray(reference, dtype=float)
        if reference.shape != (self.horizon, N_REF):
            raise ValueError(f"reference must have shape ({self.horizon}, {N_REF}), got {reference.shape}")
        res = self.solver.solve(pack_params(state, self.u_prev, reference), self._w0)
        self.stats.solves += 1
        self.stats.solve_seconds.append(res.seconds)
        self.stats.solve_cpu_seconds.append(res.cpu_seconds)
        if res.success:
            plan = res.w.reshape(self.horizon, N_CONTROLS)
            # Warm start: the plan shifted by one step, last control repeated.
            self._w0 = np.concatenate([res.w[N_CONTROLS:], res.w[-N_CONTROLS:]])
            u = plan[0]
            cost = res.cost
        else:
            self.stats.fallbacks += 1
            u = self.safe_command(state, reference)
            plan = np.tile(u, (self.horizon, 1))
            self._w0 = plan.ravel().copy()
            cost = float("nan")
        self.u_prev = np.asarray(u, dtype=float)
        return MPCCommand(float(u[0]), float(u[1]), plan, cost, res.success)

    def predict(self, state: np.ndarray, plan: np.ndarray) -> np.ndarray:
        """(N, 4) states the model predicts under a plan (for plots and tests, off the hot path)."""
        return rollout_np(np.asarray(state, float), plan, self.config.dt)

    def safe_command(self, state: np.ndarray, reference: np.ndarray) -> np.ndarray:
        """Brake towards standstill and steer back to the reference heading, within bounds."""
        b, dt = self.config.bounds, self.config.dt
        speed = float(state[3])
        # Decelerate at brake_decel but never past standstill within one prediction step.
        acc = -min(self.config.brake_decel, max(speed, 0.0) / dt)
        # Hold lane: proportional steering on the heading error to the first reference point.
        steer = 0.5 * float(reference[0, 2] - state[2])
        # Stay inside the rate bounds around the last control, then inside the box bounds.
        acc = np.clip(acc, self.u_prev[0] - b.jerk_max * dt, self.u_prev[0] + b.jerk_max * dt)
        steer = np.clip(steer, self.u_prev[1] - b.steer_rate_max * dt, self.u_prev[1] + b.steer_rate_max * dt)
        return np.array([np.clip(acc, b.acc_min, b.acc_max), np.clip(steer, -b.steer_max, b.steer_max)])
