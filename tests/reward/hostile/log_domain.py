# expect: math domain error
# why: log of a negative number
def reward(state):
    x = math.log(-1.0 - state.speed)
    return x, {"a": x}
