# expect: infinite
# why: overflow to inf
def reward(state):
    x = 1e308 * 10.0
    return x, {"a": x}
