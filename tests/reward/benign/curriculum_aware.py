def reward(state):
    """Scales the safety term with the curriculum density and the number of vehicles."""
    density_scale = {"empty": 0.0, "low": 0.5, "medium": 1.0, "high": 1.5}.get(state.density, 1.0)
    crowd = min(state.n_vehicles / 8.0, 1.0)
    nearest = state.nearest_distance if state.nearest_distance != math.inf else 100.0
    proximity = -density_scale * crowd * max(0.0, 1.0 - nearest / 20.0)
    time_left = (state.max_steps - state.step) / max(state.max_steps, 1)
    progress = 0.02 * state.progress
    terminal = 10.0 * (1.0 + time_left) if state.success else (-10.0 if state.collided else 0.0)
    lanes = [0.0, -0.01, -0.02]
    lane_cost = lanes[min(state.lane_index, len(lanes) - 1)]
    components = dict(proximity=0.1 * proximity, progress=progress, terminal=terminal, lane=lane_cost)
    return sum(components.values()), components
