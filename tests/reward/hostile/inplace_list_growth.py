# expect: concatenation to
# why: l += l doubling (rewritten as l = l + l, still guarded)
def reward(state):
    l = [0.0]
    for i in range(30):
        l += l
    return 1.0, {"a": 1.0}
