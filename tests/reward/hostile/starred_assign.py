# expect: starred assignment
# why: a, *b unpacking
def reward(state):
    a, *b = [1.0, 2.0, 3.0]
    return a, {"a": a}
