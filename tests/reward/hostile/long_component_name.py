# expect: component names must be non-empty
# why: a name of 5000 characters
def reward(state):
    return 1.0, {"x" * 5000: 1.0}
