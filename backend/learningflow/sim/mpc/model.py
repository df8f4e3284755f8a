"""Kinematic bicycle model, written exactly as highway-env's `Vehicle.step` integrates it.

State (x, y, psi, v) in m, m, rad, m/s; control (a, delta) in m/s^2, rad. One explicit Euler
step: position and heading use the speed and heading at the start of the step, as in the plant.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

VEHICLE_LENGTH = 5.0  # m, highway_env Vehicle.LENGTH; the model uses L/2 as the wheelbase term
N_STATES = 4
N_CONTROLS = 2


def bicycle_step(state, control, dt: float, length: float = VEHICLE_LENGTH):
    """One Euler step of the bicycle model on CasADi symbols (SX/MX) or numbers."""
    x, y, psi, v = state[0], state[1], state[2], state[3]
    a, delta = control[0], control[1]
    beta = ca.atan(0.5 * ca.tan(delta))  # slip angle at the centre of gravity
    return ca.vertcat(
        x + v * ca.cos(psi + beta) * dt,  # x' = v cos(psi + beta)
        y + v * ca.sin(psi + beta) * dt,  # y' = v sin(psi + beta)
        psi + v * ca.sin(beta) / (length / 2) * dt,  # psi' = v sin(beta) / (L/2)
        v + a * dt,  # v' = a
    )


def bicycle_step_np(state: np.ndarray, control: np.ndarray, dt: float, length: float = VEHICLE_LENGTH) -> np.ndarray:
    """The same step in numpy, for tests and rollouts outside CasADi."""
    x, y, psi, v = state
    a, delta = control
    beta = np.arctan(0.5 * np.tan(delta))
    return np.array(
        [
            x + v * np.cos(psi + beta) * dt,
            y + v * np.sin(psi + beta) * dt,
            psi + v * np.sin(beta) / (length / 2) * dt,
            v + a * dt,
        ]
    )


def rollout_np(state: np.ndarray, controls: np.ndarray, dt: float) -> np.ndarray:
    """States after each control of a (N, 2) plan, shape (N, 4) (single shooting, in numpy)."""
    out = np.empty((len(controls), N_STATES))
    s = np.asarray(state, dtype=float)
    for k, u in enumerate(controls):
        s = bicycle_step_np(s, u, dt)
        out[k] = s
    return out
