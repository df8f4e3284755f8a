def reward(state):
    # Text2Reward-style: staged weights and a dict built in a loop
    weights = {"progress": 0.05, "lane": 0.02, "gap": 0.1, "comfort": 0.01}
    raw = {}
    raw["progress"] = max(min(state.progress, 5.0), -5.0)
    raw["lane"] = 1.0 if state.on_target_lane else 0.0
    raw["gap"] = -1.0 if state.front_gap < 10.0 else 0.0
    raw["comfort"] = -1.0 if state.lane_changed else 0.0
    components = {}
    for name, value in raw.items():
        components[name] = weights.get(name, 0.0) * value
    components["outcome"] = 10.0 * state.success - 10.0 * state.collided
    total = 0.0
    for value in components.values():
        total += value
    return total, components
