# expect: loop iterations
# why: 5000 x 5000 nested loops
def reward(state):
    n = 0.0
    for i in range(5000):
        for j in range(5000):
            n = n + 1.0
    return n, {"a": n}
