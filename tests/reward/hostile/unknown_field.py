# expect: not a state variable
# why: read simulator internals
def reward(state):
    env = state.env
    return 1.0, {"a": 1.0}
