# expect: must be a dict
# why: components as a list
def reward(state):
    return 1.0, [1.0]
