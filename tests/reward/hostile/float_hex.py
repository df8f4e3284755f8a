# expect: `.hex` is not allowed
# why: method of a number
def reward(state):
    s = (1.0).hex()
    return 1.0, {"a": 1.0}
