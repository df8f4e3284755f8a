# expect: beyond the limit
# why: a reward of 1e9 per step
def reward(state):
    x = 1e9 * (1.0 + state.speed)
    return x, {"a": x}
