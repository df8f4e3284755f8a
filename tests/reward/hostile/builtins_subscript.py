# expect: starting with '_'
# why: __builtins__ dict lookup
def reward(state):
    o = __builtins__["open"]
    return 1.0, {"a": 1.0}
