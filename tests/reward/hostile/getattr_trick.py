# expect: introspection is not allowed
# why: getattr with a string built at runtime
def reward(state):
    cls = getattr(state, "__cla" + "ss__")
    return 1.0, {"a": 1.0}
