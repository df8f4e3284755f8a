# expect: loop iterations
# why: 10000 x 10000 nested loops
def reward(state):
    n = 0.0
    for i in range(10000):
        for j in range(10000):
            n = n + 1.0
    return n, {"a": n}
