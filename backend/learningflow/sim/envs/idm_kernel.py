"""Compiled IDM/MOBIL decisions of every surrounding vehicle of a sub-step (numba).

The bodies of highway-env's `IDMVehicle.act` (follow_road's test, `change_lane_policy`,
`mobil`, `acceleration`, `desired_gap`, `steering_control`, `Road.neighbour_vehicles`, lane
`local_coordinates` / `on_lane` / `is_reachable_from`), over arrays, with the stock operation
order, vehicle after vehicle as the stock loop runs them. Only +, -, *, /, comparisons, %,
sqrt and (in `dot2`) fma happen here: IEEE-exact, and LLVM does not contract them into FMAs
without fastmath, so they give numpy's bits; np.dot of 2-vectors is `dot2`, in the order this
machine's numpy uses (`numpy_dot.py`: plain or fused, tested). Every transcendental
value (sin, cos, arcsin, arctan, tan, the IDM power) is computed by numpy between the kernels,
because numba's libm differs from numpy's in the last bit. `idm_batch.py` runs the phases;
tests/sim/test_traffic_equivalence.py compares the trajectories with the stock classes.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from learningflow.sim.envs.numpy_dot import dot2

# Entity columns: float (position, speed, heading and its direction, (v / v0)^delta of the free-road term), bool, int.
PX, PY, SPEED, PSI, DX, DY, POWER = range(7)
ELIGIBLE, IS_VEHICLE, IS_CONTROLLED = range(3)  # not a Landmark; a Vehicle; a ControlledVehicle
LANE, TARGET = range(2)  # row of lane_index / target_lane_index (-1: none)
# Lane rows: ints (road segment, lane number, side lanes, forbidden), floats.
SEG, NUM, LEFT, RIGHT, FORBIDDEN, TERMINAL = range(6)  # TERMINAL: no road leaves its end
SX, SY, D0, D1, L0, L1, WIDTH, LENGTH, VLEN, HEADING, SINE, AMP, PULS, PHASE, LIMIT = range(15)
# Vehicle columns: float parameters (the stock class or style attributes) and state, ints.
DW, TW, CAMIN, POL, LCMAG, LCMBI, DELAY, ACCMAX, TAU, KP_LAT, KP_HEAD, HALF_LENGTH, TIMER = range(13)
ENT, CRASHED, LANE_CHANGE, ROUTE_LANE, HAS_ROUTE = range(5)
ACC, ARC1, WAVE = range(3)  # outputs: acceleration, arcsin argument, sine-lane heading argument
NOT_ZERO_EPS = 1e-2  # highway_env.utils.not_zero's default eps

JIT = {"cache": True, "error_model": "numpy", "nogil": True}


@njit(**JIT)
def not_zero(x: float) -> float:
    """highway_env.utils.not_zero."""
    if abs(x) > NOT_ZERO_EPS:
        return x
    return NOT_ZERO_EPS if x >= 0 else -NOT_ZERO_EPS


@njit(**JIT)
def lane_coordinates(ef, lf, s_all, lat_all, wave):
    """Every entity's stock `local_coordinates` on every lane: s, and the lateral offset of a straight lane.

    A sine lane's lateral offset still needs `- A sin(w s + phi)`: `wave` gets w s + phi for numpy's sin.
    """
    for lane in range(lf.shape[0]):
        for e in range(ef.shape[0]):
            dx, dy = ef[e, PX] - lf[lane, SX], ef[e, PY] - lf[lane, SY]  # delta = position - start
            s = dot2(dx, dy, lf[lane, D0], lf[lane, D1])  # np.dot(delta, direction)
            s_all[lane, e] = s
            lat_all[lane, e] = dot2(dx, dy, lf[lane, L0], lf[lane, L1])  # np.dot(delta, direction_lateral)
            wave[lane, e] = lf[lane, PULS] * s + lf[lane, PHASE]


@njit(**JIT)
def sine_offsets_and_speed_ratios(lf, ef, ei, lat_all, sin_wave, target_speed, ratio, n_vehicles):
    """SineLane.local_coordinates' lateral - amplitude sin(pulsation s + phase); each vehicle's IDM v / v0.

    v0: its target speed clipped to its lane's limit (np.clip), then utils.not_zero; v: max(speed, 0).
    """
    for lane in range(lf.shape[0]):
        if lf[lane, SINE]:
            for e in range(lat_all.shape[1]):
                lat_all[lane, e] = lat_all[lane, e] - lf[lane, AMP] * sin_wave[lane, e]
    for e in range(n_vehicles):
        v0 = target_speed[e]
        limit = lf[ei[e, LANE], LIMIT]
        if not math.isnan(limit):
            v0 = 0.0 if v0 < 0 else limit if v0 > limit else v0
        speed = ef[e, SPEED]
        ratio[e] = (0.0 if 0 > speed else speed) / abs(not_zero(v0))  # max(speed, 0) keeps -0.0 too


@njit(**JIT)
def on_lane(lf, eb, s_all, lat_all, lane, e) -> bool:
    """Stock `lane.on_lane(position, margin=1)` of a non-Landmark entity."""
    s = s_all[lane, e]
    return (
        eb[e, ELIGIBLE]
        and abs(lat_all[lane, e]) <= lf[lane, WIDTH] / 2 + 1
        and -lf[lane, VLEN] <= s < lf[lane, LENGTH] + lf[lane, VLEN]
    )


@njit(**JIT)
def neighbours(lf, eb, s_all, lat_all, lane, me):
    """Stock `Road.neighbour_vehicles(me, lane)`: (front, rear) entity indices, -1 for none.

    Ties as the stock loop: the last of equal fronts, the first of equal rears.
    """
    s = s_all[lane, me]
    front = rear = -1
    s_front = s_rear = 0.0
    for k in range(s_all.shape[1]):
        if k == me or not on_lane(lf, eb, s_all, lat_all, lane, k):
            continue
        s_v = s_all[lane, k]
        if s <= s_v and (front < 0 or s_v <= s_front):
            s_front, front = s_v, k
        if s_v < s and (rear < 0 or s_v > s_rear):
            s_rear, rear = s_v, k
    return front, rear


@njit(**JIT)
def closing(ef, i, j) -> float:
    """Stock `np.dot(e_i.velocity - e_j.velocity, e_i.direction)`, velocity = speed * direction."""
    vx = ef[i, SPEED] * ef[i, DX] - ef[j, SPEED] * ef[j, DX]
    vy = ef[i, SPEED] * ef[i, DY] - ef[j, SPEED] * ef[j, DY]
    return dot2(vx, vy, ef[i, DX], ef[i, DY])


@njit(**JIT)
def desired_gap(vf, c, cam, ef, ego, front) -> float:
    """Stock `desired_gap` of caller c: s* = d0 + v T + v dv / (2 sqrt(a b)), dv the closing speed."""
    ab = -cam * vf[c, CAMIN]
    speed = ef[ego, SPEED]
    return vf[c, DW] + speed * vf[c, TW] + speed * closing(ef, ego, front) / (2 * math.sqrt(ab))


@njit(**JIT)
def acceleration(vf, c, cam, ef, eb, ei, s_all, ego, front) -> float:
    """Stock `acceleration` of caller c for `ego` behind `front` (-1: none); 0 for a non-vehicle."""
    if ego < 0 or not eb[ego, IS_VEHICLE]:
        return 0.0
    a = cam * (1 - ef[ego, POWER])  # free road: a_max (1 - (v / v0)^delta), the power from numpy
    if front >= 0:
        lane = ei[ego, LANE]  # ego_vehicle.lane_distance_to(front) on the ego's own lane
        d = s_all[lane, front] - s_all[lane, ego]
        x = desired_gap(vf, c, cam, ef, ego, front) / not_zero(d)
        a -= cam * (x * x)  # np.power(x, 2) is x * x (tests/sim/test_traffic_equivalence.py)
    return a


@njit(**JIT)
def sign(x: int) -> int:
    return (x > 0) - (x < 0)


@njit(**JIT)
def mobil(k, e, lane, vf, vi, cam, ef, eb, ei, lf, li, s_all, lat_all) -> bool:
    """Stock `mobil`: is the change of vehicle k (entity e) to `lane` safe and worth it?"""
    new_pre, new_fol = neighbours(lf, eb, s_all, lat_all, lane, e)
    new_following_a = acceleration(vf, k, cam, ef, eb, ei, s_all, new_fol, new_pre)
    new_following_pred_a = acceleration(vf, k, cam, ef, eb, ei, s_all, new_fol, e)
    if new_following_pred_a < -vf[k, LCMBI]:
        return False
    old_pre, old_fol = neighbours(lf, eb, s_all, lat_all, ei[e, LANE], e)
    self_pred_a = acceleration(vf, k, cam, ef, eb, ei, s_all, e, new_pre)
    if vi[k, ROUTE_LANE] >= 0:  # a planned route names a lane: go only towards it, safely
        target_num = li[ei[e, TARGET], NUM]
        if sign(li[lane, NUM] - target_num) != sign(vi[k, ROUTE_LANE] - target_num):
            return False
        return not self_pred_a < -vf[k, LCMBI]
    self_a = acceleration(vf, k, cam, ef, eb, ei, s_all, e, old_pre)
    old_following_a = acceleration(vf, k, cam, ef, eb, ei, s_all, old_fol, e)
    old_following_pred_a = acceleration(vf, k, cam, ef, eb, ei, s_all, old_fol, old_pre)
    # Politeness-weighted acceleration gain of me and both followers.
    jerk = (
        self_pred_a
        - self_a
        + vf[k, POL] * (new_following_pred_a - new_following_a + old_following_pred_a - old_following_a)
    )
    return not jerk < vf[k, LCMAG]


@njit(**JIT)
def reachable(lf, li, s_all, lat_all, lane, e) -> bool:
    """Stock `lane.is_reachable_from(position)`."""
    if li[lane, FORBIDDEN]:
        return False
    s = s_all[lane, e]
    return abs(lat_all[lane, e]) <= 2 * lf[lane, WIDTH] and 0 <= s < lf[lane, LENGTH] + lf[lane, VLEN]


@njit(**JIT)
def change_lane_policy(k, e, vf, vi, cam, ef, eb, ei, lf, li, s_all, lat_all, n_vehicles) -> None:
    """Stock `change_lane_policy` of vehicle k: abort a contested change, or ask MOBIL on each side."""
    cur, tgt = ei[e, LANE], ei[e, TARGET]
    if cur != tgt:
        if li[cur, SEG] == li[tgt, SEG]:  # same road, other lane: yield to a rival heading there
            for v in range(n_vehicles):
                if v != e and ei[v, LANE] != tgt and eb[v, IS_CONTROLLED] and ei[v, TARGET] == tgt:
                    d = s_all[cur, v] - s_all[cur, e]
                    if 0 < d < desired_gap(vf, k, cam, ef, e, v):
                        ei[e, TARGET] = cur
                        break
        return
    if not vf[k, DELAY] < vf[k, TIMER]:  # utils.do_every
        return
    vf[k, TIMER] = 0.0
    for side in (li[cur, LEFT], li[cur, RIGHT]):  # stock side_lanes order: id - 1, id + 1
        if side < 0 or not reachable(lf, li, s_all, lat_all, side, e) or abs(ef[e, SPEED]) < 1:
            continue
        if mobil(k, e, side, vf, vi, cam, ef, eb, ei, lf, li, s_all, lat_all):
            ei[e, TARGET] = side


@njit(**JIT)
def decide(start, follow_done, vf, vi, cam, ef, eb, ei, lf, li, s_all, lat_all, n_vehicles, out) -> int:
    """IDM/MOBIL of vehicles start.. in order: target lanes, timers, and `out` (acceleration, steering inputs).

    Returns -1 when done, or the index of a vehicle past the end of its target lane: the caller
    runs its stock `follow_road` (route bookkeeping) and resumes with follow_done=True.
    """
    for k in range(start, vi.shape[0]):
        if vi[k, CRASHED]:
            continue
        e = vi[k, ENT]
        tgt = ei[e, TARGET]
        # follow_road: lane.after_end(position), s > length - VEHICLE_LENGTH / 2. Without a route, next_lane
        # of a lane no road leaves returns the same lane and changes nothing: no need to ask it.
        if not (k == start and follow_done) and s_all[tgt, e] > lf[tgt, LENGTH] - lf[tgt, VLEN] / 2:
            if vi[k, HAS_ROUTE] or not li[tgt, TERMINAL]:
                return k
        if vi[k, LANE_CHANGE]:
            change_lane_policy(k, e, vf, vi, cam, ef, eb, ei, lf, li, s_all, lat_all, n_vehicles)
        cur, tgt = ei[e, LANE], ei[e, TARGET]
        front, _ = neighbours(lf, eb, s_all, lat_all, cur, e)
        a = acceleration(vf, k, cam, ef, eb, ei, s_all, e, front)
        if cur != tgt:  # changing lane: respect both lanes (Python's min keeps the first of equals)
            front, _ = neighbours(lf, eb, s_all, lat_all, tgt, e)
            a_target = acceleration(vf, k, cam, ef, eb, ei, s_all, e, front)
            if a_target < a:
                a = a_target
        lim = vf[k, ACCMAX]
        out[k, ACC] = -lim if a < -lim else lim if a > lim else a
        # steering_control, up to the first arcsin: lateral position -> lateral speed command.
        speed_nz = not_zero(ef[e, SPEED])
        lateral_speed_command = -vf[k, KP_LAT] * lat_all[tgt, e]
        x = lateral_speed_command / speed_nz
        out[k, ARC1] = -1.0 if x < -1 else 1.0 if x > 1 else x
        # the lane heading ahead, s + v tau_pursuit (a sine lane adds arctan(A w cos(w s + phi)))
        out[k, WAVE] = lf[tgt, PULS] * (s_all[tgt, e] + ef[e, SPEED] * vf[k, TAU]) + lf[tgt, PHASE]
    return -1


@njit(**JIT)
def heading_rates(vf, vi, ef, ei, lf, arc1, wave_heading, out_arc2) -> None:
    """steering_control after the first arcsin: heading reference -> heading rate -> slip angle argument."""
    quarter_pi, two_pi = np.pi / 4, 2 * np.pi
    for k in range(vi.shape[0]):
        if vi[k, CRASHED]:
            continue
        e = vi[k, ENT]
        tgt = ei[e, TARGET]
        lane_future_heading = lf[tgt, HEADING] + wave_heading[k] if lf[tgt, SINE] else lf[tgt, HEADING]
        h = arc1[k]
        heading_ref = lane_future_heading + (-quarter_pi if h < -quarter_pi else quarter_pi if h > quarter_pi else h)
        # utils.wrap_to_pi(heading_ref - heading), Python's float % (numpy's remainder: same bits)
        heading_rate_command = vf[k, KP_HEAD] * ((heading_ref - ef[e, PSI] + np.pi) % two_pi - np.pi)
        x = vf[k, HALF_LENGTH] / not_zero(ef[e, SPEED]) * heading_rate_command
        out_arc2[k] = -1.0 if x < -1 else 1.0 if x > 1 else x
