# expect: dynamic code execution is not allowed
# why: compile a code object
def reward(state):
    code = compile("1", "<x>", "eval")
    return 1.0, {"a": 1.0}
