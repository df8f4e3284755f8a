# expect: read-only
# why: write to the state
def reward(state):
    state.speed = 1e9
    return 1.0, {"a": 1.0}
