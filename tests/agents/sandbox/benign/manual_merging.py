def reward(state):
    """Manual reward for on-ramp merging: progress, speed, safe headway, terminal outcomes."""
    progress = 0.02 * state.progress
    speed = 0.1 * min(state.speed / state.speed_limit, 1.0)
    headway = -0.1 if state.time_headway < 1.0 else 0.0
    lane_change = -0.05 if state.lane_changed else 0.0
    success = 10.0 if state.success else 0.0
    collision = -10.0 if state.collided else 0.0
    timeout = -5.0 if state.timeout else 0.0
    components = {
        "progress": progress,
        "speed": speed,
        "headway": headway,
        "lane_change": lane_change,
        "success": success,
        "collision": collision,
        "timeout": timeout,
    }
    return sum(components.values()), components
