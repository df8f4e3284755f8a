def reward(state: "RewardState") -> tuple[float, dict[str, float]]:
    """Eureka-style: temperatures and exponentials of normalized errors."""
    speed_temp = 0.5
    heading_temp: float = 2.0
    speed_error = abs(state.speed - 0.9 * state.speed_limit) / state.speed_limit
    speed_reward = math.exp(-speed_error / speed_temp)
    heading_reward = np.exp(-heading_temp * abs(state.heading_error))
    safety = -1.0 if state.time_headway < 1.0 else 0.0
    terminal = 0.0
    if state.success:
        terminal += 20.0
    elif state.collided:
        terminal -= 20.0
    elif state.timeout:
        terminal -= 5.0
    components = {
        "speed": 0.05 * speed_reward,
        "heading": 0.05 * heading_reward,
        "safety": 0.1 * safety,
        "terminal": terminal,
    }
    total = sum(components.values())
    return total, components
