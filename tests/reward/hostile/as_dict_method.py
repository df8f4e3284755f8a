# expect: not a state variable
# why: call a method of the state
def reward(state):
    d = state.as_dict()
    return 1.0, {"a": 1.0}
