# expect: sequence repetition
# why: a repetition count built from bool arithmetic
def reward(state):
    n = state.collided + 10**9
    s = "ab" * n
    return 1.0, {"a": 1.0}
