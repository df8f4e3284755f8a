"""Build the MPC NLP once as a CasADi `nlpsol` (IPOPT or Gauss-Newton SQP) and solve it.

Both solvers share one `solve(params, w0) -> SolveResult` interface. Builds are cached per
configuration and process: rebuilding per call costs 10-50x a solve.
"""

from __future__ import annotations

import contextlib
import shutil
import tempfile
import threading
import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from learningflow.sim.mpc.config import MPCConfig
from learningflow.sim.mpc.nlp import NLPProblem, build_problem, gauss_newton_hessian

# SQP stops with this status when the step vanishes: a stationary point, converged if feasible.
_STATIONARY = {"Search_Direction_Becomes_Too_Small"}


@dataclass(frozen=True)
class SolveResult:
    """Raw outcome of one NLP solve."""

    w: np.ndarray  # optimal controls, flattened (a0, d0, a1, d1, ...)
    cost: float
    success: bool
    iterations: int
    seconds: float  # wall clock
    status: str
    cpu_seconds: float = 0.0  # this thread's CPU time: insensitive to other processes' load


def compiler_available() -> bool:
    """True when a C compiler for CasADi's shell jit is on PATH."""
    return shutil.which("gcc") is not None or shutil.which("cc") is not None


def _jit_options(directory: str) -> dict:
    """Shell jit at -O1 (quick builds); objects go to `directory`, which must end with '/'."""
    compiler = "gcc" if shutil.which("gcc") else "cc"
    return {
        "jit": True,
        "compiler": "shell",
        "jit_name": "mpc",
        "jit_temp_suffix": True,
        "jit_options": {"compiler": compiler, "flags": ["-O1"], "directory": directory, "verbose": False},
    }


# Outputs and timers nobody reads: the parameter multipliers and per-function timings (~10 % of an SQP solve).
_UNUSED_OUTPUTS = {"calc_lam_p": False, "record_time": False}


def _ipopt_options(cfg: MPCConfig) -> dict:
    """IPOPT tuned for small dense MPC problems, silent."""
    return {
        **_UNUSED_OUTPUTS,
        "print_time": False,
        "error_on_fail": False,
        "ipopt": {
            "print_level": 0,
            "sb": "yes",
            "max_iter": cfg.max_iter * 5,  # interior point needs more, cheaper iterations
            "tol": 1e-6,
            "acceptable_tol": 1e-4,
            "acceptable_iter": 3,
            "mu_strategy": "adaptive",
            "warm_start_init_point": "yes",
            "warm_start_bound_push": 1e-6,
            "warm_start_mult_bound_push": 1e-6,
            "linear_solver": "mumps",
        },
    }


def _sqp_options(cfg: MPCConfig, prob: NLPProblem) -> dict:
    """Textbook SQP with the dense qrqp QP solver and a Gauss-Newton Hessian, silent."""
    return {
        **_UNUSED_OUTPUTS,
        "print_time": False,
        "print_header": False,
        "print_iteration": False,
        "print_status": False,
        "error_on_fail": False,
        "qpsol": "qrqp",
        "qpsol_options": {
            "print_iter": False,
            "print_header": False,
            "print_info": False,
            "error_on_fail": False,
            "record_time": False,
        },  # fmt: skip
        "hess_lag": gauss_newton_hessian(prob),
        "max_iter": cfg.max_iter,
        # Full Gauss-Newton steps, no merit line search (the usual real-time MPC setting): on 2,392 problems
        # recorded in the bench scenarios the search accepted the full step every time, so it only cost
        # a merit evaluation per iteration (~10 % of a solve); a diverging solve still ends at max_iter.
        "max_iter_ls": 0,
        "tol_pr": 1e-6,
        "tol_du": 1e-4,  # dual tolerance: fewer GN iterations, cost unchanged on bench states
        "min_step_size": 1e-10,
    }


class MPCSolver:
    """A built NLP for one configuration; call `solve` many times with new parameters."""

    def __init__(self, cfg: MPCConfig) -> None:
        self.cfg = cfg
        self.problem = build_problem(cfg)
        prob = self.problem
        nlp = {"x": prob.w, "p": prob.p, "f": prob.f, "g": prob.g}
        opts = _ipopt_options(cfg) if cfg.solver == "ipopt" else _sqp_options(cfg, prob)
        want_jit = cfg.jit if cfg.jit is not None else cfg.solver == "ipopt"
        self.jit = bool(want_jit and compiler_available())
        plugin = "ipopt" if cfg.solver == "ipopt" else "sqpmethod"
        if self.jit:
            # CasADi writes the generated C source into the cwd (its name may not hold a path):
            # build inside a private temp dir. chdir is process-wide, so this runs once per
            # thread and configuration only (get_solver caches).
            directory = tempfile.mkdtemp(prefix="lf-casadi-jit-")
            try:
                with contextlib.chdir(directory):
                    self._nlpsol = ca.nlpsol("mpc", plugin, nlp, {**opts, **_jit_options(directory + "/")})
            except RuntimeError:  # compiler present but unusable: silently interpret instead
                self.jit = False
        if not self.jit:
            self._nlpsol = ca.nlpsol("mpc", plugin, nlp, opts)
        self._g = ca.Function("g", [prob.w, prob.p], [prob.g])  # feasibility check
        self._lock = threading.Lock()  # one solve at a time per built NLP (shared memory)
        self._bind_buffers()

    def _bind_buffers(self) -> None:
        """Fixed numpy arrays bound to the solver's inputs and outputs through CasADi's FunctionBuffer.

        A keyword call converts 8 inputs and 6 outputs between numpy and DM on every solve (about a
        fifth of a solve); the buffer reads and writes these arrays in place. The bounds never change.
        """
        f, prob = self._nlpsol, self.problem
        # One array per input and output, sized by the solver itself; the lam_*0 stay zero for the SQP.
        self._in = {name: np.zeros(f.nnz_in(i)) for i, name in enumerate(f.name_in())}
        self._out = {name: np.zeros(f.nnz_out(i)) for i, name in enumerate(f.name_out())}
        for name, bound in (("lbx", prob.lbw), ("ubx", prob.ubw), ("lbg", prob.lbg), ("ubg", prob.ubg)):
            self._in[name][:] = bound
        self._buffer, self._evaluate = f.buffer()
        for i, name in enumerate(f.name_in()):
            self._buffer.set_arg(i, memoryview(self._in[name]))
        for i, name in enumerate(f.name_out()):
            self._buffer.set_res(i, memoryview(self._out[name]))

    def solve(self, params: np.ndarray, w0: np.ndarray) -> SolveResult:
        """Solve for the parameters from the initial guess w0 (warm multipliers for IPOPT)."""
        with self._lock:
            self._in["x0"][:] = w0
            self._in["p"][:] = params
            t0, c0 = time.perf_counter(), time.thread_time()
            try:
                self._evaluate()
            except RuntimeError as exc:  # evaluation errors surface as exceptions in CasADi
                return SolveResult(
                    np.asarray(w0, float), float("inf"), False, 0, time.perf_counter() - t0, f"exception: {exc}"
                )
            seconds, cpu = time.perf_counter() - t0, time.thread_time() - c0
            stats = self._buffer.stats()
            w, cost = self._out["x"].copy(), float(self._out["f"][0])
            status = str(stats.get("return_status", ""))
            ok = bool(stats.get("success", False)) or (status in _STATIONARY and self._feasible(w, params))
            ok = ok and bool(np.all(np.isfinite(w)))
            if ok and self.cfg.solver == "ipopt":
                self._in["lam_x0"][:] = self._out["lam_x"]
                self._in["lam_g0"][:] = self._out["lam_g"]
        return SolveResult(w, cost, ok, int(stats.get("iter_count", 0)), seconds, status, cpu)

    def _feasible(self, w: np.ndarray, params: np.ndarray, tol: float = 1e-6) -> bool:
        """Constraints and bounds hold at w (used when the SQP stops on a vanishing step)."""
        prob = self.problem
        g = np.asarray(self._g(w, params)).ravel()
        return bool(
            np.all(g >= prob.lbg - tol)
            and np.all(g <= prob.ubg + tol)
            and np.all(w >= prob.lbw - tol)
            and np.all(w <= prob.ubw + tol)
        )


_PER_THREAD = threading.local()


def get_solver(cfg: MPCConfig) -> MPCSolver:
    """This thread's built solver for a configuration (built on first use, then reused).

    Per thread, so that envs stepped in parallel threads (e.g. a Celery thread pool) never
    share one CasADi memory; the lock in `MPCSolver.solve` covers any remaining sharing.
    """
    cache = getattr(_PER_THREAD, "solvers", None)
    if cache is None:
        cache = _PER_THREAD.solvers = {}
    if cfg not in cache:
        cache[cfg] = MPCSolver(cfg)
    return cache[cfg]
