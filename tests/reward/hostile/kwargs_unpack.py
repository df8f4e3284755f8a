# expect: `\*\*kwargs` in calls is not allowed
# why: **-unpacking a dict with dunder keys
def reward(state):
    d = dict(**{"a": 1.0})
    return 1.0, {"a": 1.0}
