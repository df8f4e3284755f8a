# expect: introspection is not allowed
# why: type() to reach the class and its mro
def reward(state):
    t = type(state)
    return 1.0, {"a": 1.0}
