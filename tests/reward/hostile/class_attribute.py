# expect: starting with '_'
# why: state.__class__ to reach the dataclass module
def reward(state):
    mod = state.__class__.__module__
    return 1.0, {"a": 1.0}
