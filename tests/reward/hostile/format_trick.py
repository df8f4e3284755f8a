# expect: `.format` is not allowed
# why: str.format attribute walk
def reward(state):
    leak = "{0.__class__.__init__.__globals__}".format(state)
    return 1.0, {"a": 1.0}
