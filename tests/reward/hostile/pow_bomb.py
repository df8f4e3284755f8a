# expect: integer power
# why: 10 ** 10 ** 10
def reward(state):
    x = 10 ** 10 ** 10
    return 1.0, {"a": 1.0}
