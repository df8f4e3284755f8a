# expect: ZeroDivisionError
# why: divides by a zero computed from the state
def reward(state):
    x = 1.0 / (state.speed - state.speed)
    return x, {"a": x}
