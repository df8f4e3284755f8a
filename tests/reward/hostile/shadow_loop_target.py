# expect: sequence repetition
# why: a float local reused as a loop variable over strings, to dodge the * guard
def reward(state):
    s = 0.5
    for s in ["ab"]:
        t = s * 10**9
    return 1.0, {"a": 1.0}
