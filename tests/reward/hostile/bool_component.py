# expect: got bool
# why: a bool as a component
def reward(state):
    return 1.0, {"a": 1.0, "success": state.success}
