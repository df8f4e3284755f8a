# expect: do not reassign the parameter
# why: replace the state with something else
def reward(state):
    state = {"speed": 1.0}
    return 1.0, {"a": 1.0}
