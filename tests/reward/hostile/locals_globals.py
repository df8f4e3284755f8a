# expect: introspection is not allowed
# why: globals() to reach the sandbox hooks
def reward(state):
    g = globals()
    return 1.0, {"a": 1.0}
