# expect: global is not allowed
# why: global state across calls
def reward(state):
    global counter
    counter = 1
    return 1.0, {"a": 1.0}
