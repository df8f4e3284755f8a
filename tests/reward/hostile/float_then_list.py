# expect: sequence repetition
# why: a local that is a float on one path and a list on another
def reward(state):
    x = 0.5
    if state.speed >= 0.0:
        x = [0.0]
    y = x * 10**9
    return 1.0, {"a": 1.0}
