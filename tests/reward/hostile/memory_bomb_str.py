# expect: sequence repetition
# why: 'a' * 10**9 with the count from a variable
def reward(state):
    n = 10**9
    big = state.density * n
    return 1.0, {"a": 1.0}
