# expect: syntax error
# why: not Python at all
def reward(state)
    return 1.0, {"a": 1.0}
