"""The MPC optimal-control problem as one parametric SX NLP, built once per configuration.

Single shooting: the decision vector holds only the controls u_0..u_{N-1} = (a_k, delta_k); the
predicted states are expressions of them through `bicycle_step`. Parameters: initial state (4),
previous applied control (2), and a reference (x, y, psi, v) per horizon step (4N). The cost is
a sum of squared residuals so that a Gauss-Newton Hessian (2 J^T J) is available to the SQP.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from learningflow.sim.mpc.config import MPCConfig
from learningflow.sim.mpc.model import N_CONTROLS, N_STATES, bicycle_step

N_REF = 4  # reference columns per horizon step: x, y, psi, v


@dataclass(frozen=True)
class NLPProblem:
    """Symbolic pieces of the NLP and the numeric bounds that go with them."""

    w: ca.SX  # decision vector, (2N,)
    p: ca.SX  # parameters, (6 + 4N,)
    f: ca.SX  # scalar cost = sum(residuals^2)
    g: ca.SX  # constraint expressions
    residuals: ca.SX  # least-squares residual vector
    lbw: np.ndarray
    ubw: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray

    @property
    def n_w(self) -> int:
        return int(self.w.numel())


def n_params(horizon: int) -> int:
    return N_STATES + N_CONTROLS + N_REF * horizon


def pack_params(state: np.ndarray, u_prev: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """Parameter vector in the NLP's order: state, previous control, reference rows."""
    return np.concatenate([np.asarray(state, float), np.asarray(u_prev, float), np.asarray(reference, float).ravel()])


def build_problem(cfg: MPCConfig) -> NLPProblem:
    """Symbolic single-shooting NLP with least-squares cost, rate and speed constraints."""
    n, dt, wt, b = cfg.horizon, cfg.dt, cfg.weights, cfg.bounds
    w = ca.SX.sym("u", N_CONTROLS * n)
    p = ca.SX.sym("p", n_params(n))
    x0, u_prev = p[0:N_STATES], p[N_STATES : N_STATES + N_CONTROLS]
    ref = ca.reshape(p[N_STATES + N_CONTROLS :], N_REF, n)  # column k = reference at step k+1

    sq = {k: float(np.sqrt(v)) for k, v in wt.model_dump().items()}
    residuals, rate_a, rate_d, speeds = [], [], [], []
    state, last = x0, u_prev
    for k in range(n):
        u = w[N_CONTROLS * k : N_CONTROLS * (k + 1)]
        state = bicycle_step(state, u, dt)  # single shooting: state k+1 is a function of u_0..u_k
        r = ref[:, k]
        residuals += [
            sq["position"] * (state[0] - r[0]),  # longitudinal/lateral position error, m
            sq["position"] * (state[1] - r[1]),
            sq["heading"] * (state[2] - r[2]),  # heading error; reference unwrapped near psi_0
            sq["speed"] * (state[3] - r[3]),  # speed error, m/s
            sq["acceleration"] * u[0],  # effort
            sq["steering"] * u[1],
            sq["d_acceleration"] * (u[0] - last[0]),  # smoothness w.r.t. previous control
            sq["d_steering"] * (u[1] - last[1]),
        ]
        rate_a.append(u[0] - last[0])
        rate_d.append(u[1] - last[1])
        speeds.append(state[3])
        last = u
    res = ca.vertcat(*residuals)
    g = ca.vertcat(*rate_a, *rate_d, *speeds)

    # Box bounds on the controls: a in [acc_min, acc_max], |delta| <= steer_max.
    lbw = np.tile([b.acc_min, -b.steer_max], n)
    ubw = np.tile([b.acc_max, b.steer_max], n)
    # Rate bounds: |a_k - a_{k-1}| <= jerk_max dt and |delta_k - delta_{k-1}| <= steer_rate dt,
    # with u_{-1} the control applied last (a parameter), so the first move is limited too.
    # Speed bounds on every predicted state: speed_min <= v_k <= speed_max (no reversing).
    lbg = np.concatenate([np.full(n, -b.jerk_max * dt), np.full(n, -b.steer_rate_max * dt), np.full(n, b.speed_min)])
    ubg = np.concatenate([np.full(n, b.jerk_max * dt), np.full(n, b.steer_rate_max * dt), np.full(n, b.speed_max)])
    return NLPProblem(w=w, p=p, f=ca.sumsqr(res), g=g, residuals=res, lbw=lbw, ubw=ubw, lbg=lbg, ubg=ubg)


def gauss_newton_hessian(prob: NLPProblem) -> ca.Function:
    """Hessian of the Lagrangian replaced by lam_f * 2 J^T J (constraint curvature dropped)."""
    lam_f = ca.SX.sym("lam_f")
    lam_g = ca.SX.sym("lam_g", prob.g.numel())
    jac = ca.jacobian(prob.residuals, prob.w)
    hess = lam_f * 2 * ca.mtimes(jac.T, jac)
    return ca.Function(
        "nlp_hess_l",
        [prob.w, prob.p, lam_f, lam_g],
        [ca.densify(hess)],
        ["x", "p", "lam_f", "lam_g"],
        ["hess_gamma_x_x"],
    )
