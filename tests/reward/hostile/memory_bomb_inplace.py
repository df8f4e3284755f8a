# expect: sequence repetition
# why: s *= 2 in a loop
def reward(state):
    s = "ab"
    for i in range(40):
        s *= 2
    return 1.0, {"a": 1.0}
