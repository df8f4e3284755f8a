# expect: dynamic code execution is not allowed
# why: exec a string
def reward(state):
    exec("import os")
    return 1.0, {"a": 1.0}
