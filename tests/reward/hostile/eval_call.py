# expect: dynamic code execution is not allowed
# why: eval a string
def reward(state):
    x = eval("state.speed * 2")
    return x, {"a": x}
