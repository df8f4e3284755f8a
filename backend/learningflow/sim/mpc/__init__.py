"""CasADi model predictive controller tracking the RL decision (bicycle model, single shooting)."""

from learningflow.sim.mpc.config import SOLVERS, MPCBounds, MPCConfig, MPCWeights
from learningflow.sim.mpc.controller import MPCCommand, MPCController, MPCStats
from learningflow.sim.mpc.model import bicycle_step, bicycle_step_np
from learningflow.sim.mpc.solvers import MPCSolver, compiler_available, get_solver

__all__ = [
    "SOLVERS",
    "MPCBounds",
    "MPCCommand",
    "MPCConfig",
    "MPCController",
    "MPCSolver",
    "MPCStats",
    "MPCWeights",
    "bicycle_step",
    "bicycle_step_np",
    "compiler_available",
    "get_solver",
]
