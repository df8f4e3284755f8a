# expect: returns a 3-tuple
# why: returns an extra value
def reward(state):
    return 1.0, {"a": 1.0}, "info"
