"""Compiled parts of a traffic sub-step (numba): action clipping, bicycle model, lane lookup, collision pruning.

`clip_actions` and `integrate` are the stock `Vehicle.clip_actions` / `Vehicle.step` arithmetic in
its operation order (the sin, cos, tan and arctan come from numpy, as in `idm_kernel`). The lane
lookup and the collision pruning only *bound* distances: every bound keeps a margin (MARGIN) far
above its rounding error and the stock scalar code decides whenever the bound cannot, so their
results equal the stock ones although their own arithmetic is not the stock one.
"""

from __future__ import annotations

import math

from numba import njit

MARGIN = 1e-6  # m (or rad): pruning slack, >> float rounding of the bounds
JIT = {"cache": True, "error_model": "numpy", "nogil": True}

# Vehicle columns of `state`: position, heading, speed, steering and acceleration commands, limits.
PX, PY, PSI, SPEED, STEER, ACC, MAX_SPEED, MIN_SPEED, HALF_LENGTH, CRASHED = range(10)
# Lane columns of the lookup bounds: base line start . direction / lateral, directions, length, heading.
OFF_S, OFF_R, D0, D1, L0, L1, LENGTH, HEADING, AMP, EXACT = range(10)


@njit(**JIT)
def clip_actions(state) -> None:
    """Stock `clip_actions`: a crashed vehicle brakes straight; speed outside its limits is pulled back."""
    for i in range(state.shape[0]):
        speed = state[i, SPEED]
        if state[i, CRASHED]:
            state[i, STEER] = 0.0
            state[i, ACC] = -1.0 * speed
        if speed > state[i, MAX_SPEED]:
            bound = 1.0 * (state[i, MAX_SPEED] - speed)
            if bound < state[i, ACC]:  # min(acceleration, bound)
                state[i, ACC] = bound
        elif speed < state[i, MIN_SPEED]:
            bound = 1.0 * (state[i, MIN_SPEED] - speed)
            if bound > state[i, ACC]:  # max(acceleration, bound)
                state[i, ACC] = bound


@njit(**JIT)
def integrate(state, cos_course, sin_course, sin_beta, dt) -> None:
    """Kinematic bicycle model at the centre of gravity (slip angle beta = atan(tan(delta) / 2)).

    position += v (cos(psi + beta), sin(psi + beta)) dt; psi += v sin(beta) / (l / 2) dt; v += a dt.
    """
    for i in range(state.shape[0]):
        speed = state[i, SPEED]
        state[i, PX] = state[i, PX] + speed * cos_course[i] * dt
        state[i, PY] = state[i, PY] + speed * sin_course[i] * dt
        state[i, PSI] = state[i, PSI] + speed * sin_beta[i] / state[i, HALF_LENGTH] * dt
        state[i, SPEED] = speed + state[i, ACC] * dt


@njit(**JIT)
def closest_lanes(state, bounds, out) -> None:
    """Per vehicle the only lane that can be `get_closest_lane_index`'s, or -1 when several can.

    Lower bound of the stock distance |r| + max(s - length, 0) + max(-s, 0) + |wrapped heading
    error| on a straight lane (exact there) or a sine lane (|r| >= |r_base| - |amplitude|, heading
    term >= 0); only lanes whose bound reaches the best exact distance + MARGIN can be the argmin.
    """
    n_lanes = bounds.shape[0]
    for i in range(state.shape[0]):
        px, py, psi = state[i, PX], state[i, PY], state[i, PSI]
        best = math.inf
        for k in range(n_lanes):
            if bounds[k, EXACT]:
                best = min(best, _bound(bounds, k, px, py, psi))
        found, count = -1, 0
        for k in range(n_lanes):
            if _bound(bounds, k, px, py, psi) <= best + MARGIN:
                found, count = k, count + 1
        out[i] = found if count == 1 else -1


@njit(**JIT)
def _bound(bounds, k, px, py, psi) -> float:
    s = px * bounds[k, D0] + py * bounds[k, D1] - bounds[k, OFF_S]
    r = px * bounds[k, L0] + py * bounds[k, L1] - bounds[k, OFF_R]
    dist = max(abs(r) - bounds[k, AMP], 0.0) + max(max(s - bounds[k, LENGTH], -s), 0.0)
    if bounds[k, EXACT]:
        dist += abs((psi - bounds[k, HEADING] + math.pi) % (2 * math.pi) - math.pi)
    return dist


@njit(**JIT)
def collision_pairs(everyone, n, dt, pairs) -> int:
    """(i, j) pairs, i a vehicle and j > i any entity, whose stock `handle_collisions` may act; returns their count.

    `everyone` columns: x, y, heading, speed, length, width, diagonal. A pair is dropped when the stock
    sphere test rejects it, or when the lateral axis of i's rectangle separates the two rectangles, swept
    by one sub-step's motion: then the stock separating-axis test finds no intersection, now or coming.
    """
    count = 0
    for i in range(n):
        xi, yi, hi, vi = everyone[i, 0], everyone[i, 1], everyone[i, 2], everyone[i, 3]
        reach = everyone[i, 6] / 2 + vi * dt + MARGIN
        nx, ny = -math.sin(hi), math.cos(hi)  # lateral axis of rectangle i
        for j in range(i + 1, everyone.shape[0]):
            dx, dy = everyone[j, 0] - xi, everyone[j, 1] - yi
            if math.hypot(dx, dy) > reach + everyone[j, 6] / 2:
                continue
            rel = everyone[j, 2] - hi
            # rectangle j spans (L_j |sin(rel)| + W_j |cos(rel)|) / 2 around its centre on i's lateral axis
            gap = abs(dx * nx + dy * ny) - everyone[i, 5] / 2
            gap -= (everyone[j, 4] * abs(math.sin(rel)) + everyone[j, 5] * abs(math.cos(rel))) / 2
            vj = everyone[j, 3]
            wx = (vi * math.cos(hi) - vj * math.cos(everyone[j, 2])) * dt
            wy = (vi * math.sin(hi) - vj * math.sin(everyone[j, 2])) * dt
            if gap - abs(wx * nx + wy * ny) <= MARGIN:
                pairs[count, 0], pairs[count, 1] = i, j
                count += 1
    return count
