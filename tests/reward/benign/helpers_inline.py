def reward(state):
    values = [state.speed / state.speed_limit, 1.0]
    speed_ratio = min(*values)
    smooth = round(np.tanh(2.0 * speed_ratio), 6)
    gaps = sorted([state.front_gap, state.rear_gap, 50.0])
    closest = gaps[0]
    flags = [state.collided, state.success, state.timeout]
    ended = any(flags)
    a, b = 0.1 * smooth, (-0.05 if closest < 5.0 else 0.0)
    scaled = [0.5 * x for x in (a, b) if x != 0.0]
    bonus = sum(scaled) if not ended else 0.0
    squared = state.heading_error ** 2
    exponent = 2 ** state.lane_index
    components = {
        "speed": a,
        "gap": b,
        "bonus": 0.0 * bonus,
        "heading": -0.1 * squared,
        "lane": -0.001 * exponent,
        "end": (10.0 if state.success else 0.0) + (-10.0 if state.collided else 0.0),
    }
    for i, key in enumerate(["speed", "gap"]):
        components[key] = components[key] * (1.0 + 0.0 * i)
    return sum(components.values()), components
