# expect: concatenation to
# why: doubling a list by concatenation
def reward(state):
    l = [0.0]
    for i in range(40):
        l = l + l
    return 1.0, {"a": 1.0}
