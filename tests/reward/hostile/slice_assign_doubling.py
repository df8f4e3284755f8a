# expect: slice assignment
# why: l[0:0] = l doubles a list in place without any + or *
def reward(state):
    l = [0.0]
    for i in range(40):
        l[0:0] = l
    return 1.0, {"a": 1.0}
