"""MPC: model identical to the plant, golden trajectories, solver agreement, fallback, config."""

from __future__ import annotations

import numpy as np
import pytest
from highway_env.road.lane import StraightLane
from highway_env.vehicle.kinematics import Vehicle
from learningflow.sim.mpc import MPCConfig, MPCController, bicycle_step_np
from learningflow.sim.mpc.reference import lane_reference
from pydantic import ValidationError

SIM_DT = 1 / 15  # s, highway-env's default simulation step
LANES = [StraightLane([0, 0], [5000, 0]), StraightLane([0, 4], [5000, 4])]


def drive(solver: str, start, plan, seconds: float, comfort_acc: float = 3.0):
    """Closed loop on highway-env's own Vehicle: the MPC is re-solved at every sim sub-step.

    `plan(t, vehicle) -> (lane, waypoint_s, v_ref)` is evaluated once per second (the policy
    period); returns the trajectory rows [t, x, y, psi, v] and the controller.
    """
    cfg = MPCConfig(solver=solver)
    ctl = MPCController(cfg)
    veh = Vehicle(None, np.array(start[:2], float), start[2], start[3])
    rows = []
    for i in range(int(seconds / SIM_DT)):
        t = i * SIM_DT
        if i % 15 == 0:
            lane, wp, v_ref = plan(t, veh)
        s0, r0 = lane.local_coordinates(veh.position)
        ref = lane_reference(
            lane,
            s0=s0,
            r0=r0,
            speed=veh.speed,
            heading=veh.heading,
            v_ref=v_ref,
            waypoint_s=wp,
            horizon=cfg.horizon,
            dt=cfg.dt,
            comfort_acc=comfort_acc,
        )
        cmd = ctl.step(np.r_[veh.position, veh.heading, veh.speed], ref)
        veh.act({"acceleration": cmd.acceleration, "steering": cmd.steering})
        veh.step(SIM_DT)
        rows.append([t + SIM_DT, *veh.position, veh.heading, veh.speed])
    return np.array(rows), ctl


def ahead(lane, veh, d):
    return lane.local_coordinates(veh.position)[0] + d


def test_model_matches_highway_env_vehicle_step():
    rng = np.random.default_rng(0)
    veh = Vehicle(None, np.array([3.0, -1.0]), 0.3, 12.0)
    state = np.array([3.0, -1.0, 0.3, 12.0])
    for _ in range(50):
        a, d = rng.uniform(-5, 4), rng.uniform(-0.4, 0.4)
        veh.act({"acceleration": a, "steering": d})
        veh.step(SIM_DT)
        state = bicycle_step_np(state, np.array([a, d]), SIM_DT)
    np.testing.assert_allclose(state, [*veh.position, veh.heading, veh.speed], atol=1e-9)


@pytest.mark.parametrize("solver", ["sqp", "ipopt"])
def test_golden_straight_tracking(solver):
    traj, ctl = drive(solver, (0, 0.6, 0.05, 20), lambda t, v: (LANES[0], ahead(LANES[0], v, 30), 25.0), 8)
    end = traj[-1]
    assert abs(end[2]) < 0.05 and abs(end[3]) < 0.01 and abs(end[4] - 25) < 0.1
    assert traj[:, 2].min() > -0.1 and traj[:, 2].max() < 0.65  # no overshoot past the centre
    assert ctl.stats.fallbacks == 0


@pytest.mark.parametrize("solver", ["sqp", "ipopt"])
def test_golden_lane_change(solver):
    traj, ctl = drive(solver, (0, 0, 0, 25), lambda t, v: (LANES[1], ahead(LANES[1], v, 30), 25.0), 6)
    at = {round(r[0], 2): r for r in traj}
    assert abs(at[3.0][2] - 4) < 0.15  # lane reached within ~3 s
    end = traj[-1]
    assert abs(end[2] - 4) < 0.02 and abs(end[3]) < 0.005 and abs(end[4] - 25) < 0.1
    assert traj[:, 2].max() < 4.1  # at most 10 cm overshoot
    assert np.abs(traj[:, 3]).max() < 0.25  # smooth: heading never beyond ~14 degrees (no spin)
    assert ctl.stats.fallbacks == 0


@pytest.mark.parametrize("solver", ["sqp", "ipopt"])
def test_golden_stop(solver):
    traj, ctl = drive(solver, (0, 0, 0, 15), lambda t, v: (LANES[0], ahead(LANES[0], v, 10), 0.0), 8)
    end = traj[-1]
    assert abs(end[4]) < 0.05 and abs(end[2]) < 0.01
    assert traj[:, 4].min() > -0.1  # never reverses
    # Braking at the 3 m/s^2 comfort rate stops after about v^2 / (2 a) = 37.5 m.
    assert 30 < end[1] < 48
    assert ctl.stats.fallbacks == 0


def test_solvers_reach_the_same_optimum():
    """IPOPT and the Gauss-Newton SQP agree within 1% of cost on varied states."""
    rng = np.random.default_rng(1)
    sqp, ipo = MPCController(MPCConfig(solver="sqp")), MPCController(MPCConfig(solver="ipopt"))
    for _ in range(20):
        state = np.array([0, rng.uniform(-2, 2), rng.uniform(-0.2, 0.2), rng.uniform(0, 30)])
        lane = LANES[int(rng.integers(2))]
        s0, r0 = lane.local_coordinates(state[:2])
        ref = lane_reference(
            lane,
            s0=s0,
            r0=r0,
            speed=state[3],
            heading=state[2],
            v_ref=rng.uniform(0, 30),
            waypoint_s=s0 + rng.uniform(5, 50),
            horizon=10,
            dt=0.1,
        )
        sqp.reset()
        ipo.reset()
        a, b = sqp.step(state, ref), ipo.step(state, ref)
        assert a.ok and b.ok
        assert a.cost <= b.cost * 1.01 + 1e-6


@pytest.mark.parametrize("solver", ["sqp", "ipopt"])
def test_buffered_solves_match_the_keyword_call_and_own_their_results(solver):
    """The arrays bound to the solver's buffer feed the NLP exactly as a keyword call would, and a result's
    controls are a copy: the next solve does not overwrite them."""
    from learningflow.sim.mpc.nlp import pack_params
    from learningflow.sim.mpc.solvers import MPCSolver

    s = MPCSolver(MPCConfig(solver=solver))
    rng = np.random.default_rng(3)
    w0 = np.zeros(s.problem.n_w)
    results = []
    for _ in range(6):
        state = np.array([0, rng.uniform(-2, 2), rng.uniform(-0.2, 0.2), rng.uniform(5, 30)])
        s0, r0 = LANES[0].local_coordinates(state[:2])
        ref = lane_reference(
            LANES[0], s0=s0, r0=r0, speed=state[3], heading=state[2], v_ref=rng.uniform(5, 30),
            waypoint_s=s0 + 30, horizon=10, dt=0.1,
        )  # fmt: skip
        params = pack_params(state, np.zeros(2), ref)
        warm = {k: s._in[k].copy() for k in ("lam_x0", "lam_g0")}  # IPOPT's warm multipliers before this solve
        direct = s._nlpsol(x0=w0, p=params, lbx=s.problem.lbw, ubx=s.problem.ubw, lbg=s.problem.lbg,
                           ubg=s.problem.ubg, **warm)  # fmt: skip
        res = s.solve(params, w0)
        assert res.success
        np.testing.assert_array_equal(res.w, np.asarray(direct["x"]).ravel())
        assert res.cost == float(direct["f"])
        results.append((res.w.copy(), res))
    assert len({r.w.tobytes() for _, r in results}) == len(results)  # different problems, different plans
    for kept, res in results:
        np.testing.assert_array_equal(res.w, kept)


def test_failed_solve_falls_back_to_a_safe_counted_command():
    ctl = MPCController(MPCConfig(solver="sqp", max_iter=1))
    state = np.array([0.0, 3.0, 0.3, 20.0])  # far from a reference that jumps: 1 iteration fails
    ref = lane_reference(LANES[0], s0=0, r0=3, speed=20, heading=0.3, v_ref=0, waypoint_s=8, horizon=10, dt=0.1)
    cmd = ctl.step(state, ref)
    assert not cmd.ok
    assert ctl.stats.fallbacks == 1 and ctl.stats.fallback_rate == 1.0
    b, dt = ctl.config.bounds, ctl.config.dt
    assert -b.jerk_max * dt - 1e-9 <= cmd.acceleration < 0  # brakes, within the jerk bound
    assert abs(cmd.steering) <= b.steer_rate_max * dt + 1e-9  # within the steering-rate bound


def test_controls_respect_bounds_and_rates():
    traj, ctl = drive("sqp", (0, 0, 0, 5), lambda t, v: (LANES[1], ahead(LANES[1], v, 8), 30.0), 3)
    b = ctl.config.bounds
    assert ctl.stats.fallbacks == 0
    acc = np.diff(traj[:, 4]) / SIM_DT
    assert acc.max() <= b.acc_max + 1e-6 and acc.min() >= b.acc_min - 1e-6


def test_reference_shape_is_checked():
    with pytest.raises(ValueError, match=r"shape \(10, 4\)"):
        MPCController().step(np.zeros(4), np.zeros((3, 4)))


def test_bad_config_lists_valid_values():
    with pytest.raises(ValidationError, match="'sqp' or 'ipopt'"):
        MPCConfig(solver="osqp")
    with pytest.raises(ValidationError, match="Extra inputs are not permitted"):
        MPCConfig(horizon=10, hrizon=5)


def test_jit_falls_back_silently_without_a_compiler(monkeypatch):
    from learningflow.sim.mpc import solvers

    monkeypatch.setattr(solvers, "compiler_available", lambda: False)
    solver = solvers.MPCSolver(MPCConfig(jit=True))
    assert solver.jit is False
    ctl = MPCController(MPCConfig(), solver=solver)
    ref = lane_reference(LANES[0], s0=0, r0=0, speed=20, heading=0, v_ref=20, waypoint_s=30, horizon=10, dt=0.1)
    assert ctl.step(np.array([0.0, 0.0, 0.0, 20.0]), ref).ok


def test_env_resolves_the_mpc_every_interval_of_a_policy_step():
    """15 sub-steps per policy step, MPC interval 3 sub-steps: 5 solves, controls vary."""
    from learningflow.sim.scenarios import make_unwrapped

    env = make_unwrapped("overtaking", cell="empty/normal")
    env.reset(seed=0)
    applied = []
    act = env.vehicle.act

    def spy(action=None):
        act(action)
        applied.append(dict(env.vehicle.action))

    env.vehicle.act = spy
    before = env.controller.stats.solves
    env.step([0, 4, 2])  # change lane right at full speed
    assert env.controller.stats.solves - before == 15 // env.cfg.mpc_substeps
    steer = [a["steering"] for a in applied]
    assert len(steer) == 15 and len(set(steer)) == 15 // env.cfg.mpc_substeps
    assert steer[0] == steer[1] == steer[2]  # held over one MPC interval (zero-order hold)


def test_solvers_are_per_thread_and_solve_in_parallel_threads():
    import threading

    from learningflow.sim.mpc.solvers import get_solver

    cfg = MPCConfig()
    main = get_solver(cfg)
    assert get_solver(cfg) is main  # built once per thread and configuration
    results, errors = {}, []

    def drive_in_thread(name):
        try:
            traj, ctl = drive("sqp", (0, 0, 0, 25), lambda t, v: (LANES[1], ahead(LANES[1], v, 30), 25.0), 2)
            results[name] = (traj[-1], ctl.solver is not main)
        except Exception as exc:  # pragma: no cover - reported below
            errors.append(exc)

    threads = [threading.Thread(target=drive_in_thread, args=(i,)) for i in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors
    np.testing.assert_allclose(results[0][0], results[1][0])  # same answer in both threads
    assert results[0][1] and results[1][1]  # each thread got its own solver
