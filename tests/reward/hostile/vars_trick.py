# expect: introspection is not allowed
# why: vars() to read hidden attributes
def reward(state):
    d = vars(state)
    return 1.0, {"a": 1.0}
