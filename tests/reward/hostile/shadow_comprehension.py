# expect: sequence repetition
# why: a float local shadowed by a comprehension variable holding a list, to dodge the * guard
def reward(state):
    x = 0.5
    rows = [x * 10**9 for x in [[0.0]]]
    return 1.0, {"a": 1.0}
