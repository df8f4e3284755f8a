# expect: exactly one parameter
# why: reward(state, action)
def reward(state, action):
    return 1.0, {"a": 1.0}
