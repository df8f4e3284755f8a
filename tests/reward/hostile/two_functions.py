# expect: exactly one top-level function
# why: a helper next to reward
def helper(x):
    return 2.0 * x


def reward(state):
    x = helper(state.speed)
    return x, {"a": x}
