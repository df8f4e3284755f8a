# expect: f-strings are not allowed
# why: f-string evaluating an attribute chain
def reward(state):
    name = f"{state.speed!r:>{10**9}}"
    return 1.0, {name: 1.0}
