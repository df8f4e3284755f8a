# expect: recursion is not allowed
# why: unbounded recursion
def reward(state):
    total, components = reward(state)
    return total, components
