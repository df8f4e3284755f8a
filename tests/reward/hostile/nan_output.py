# expect: NaN
# why: NaN reward
def reward(state):
    x = float("nan")
    return x, {"a": x}
