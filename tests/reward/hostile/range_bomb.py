# expect: range\(\) of
# why: a billion iterations
def reward(state):
    n = 0.0
    for i in range(10**9):
        n = n + 1.0
    return n, {"a": n}
