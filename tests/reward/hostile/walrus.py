# expect: walrus operator
# why: assignment expression
def reward(state):
    if (x := state.speed) > 1.0:
        pass
    return 1.0, {"a": 1.0}
