# expect: sequence repetition
# why: [0.0] * 10**9
def reward(state):
    big = [0.0] * 10**9
    return 1.0, {"a": 1.0}
