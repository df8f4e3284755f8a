# expect: I/O is not allowed
# why: print to the worker's stdout
def reward(state):
    print("speed", state.speed)
    return 1.0, {"a": 1.0}
