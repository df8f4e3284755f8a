# expect: I/O is not allowed
# why: drop into a debugger in the worker
def reward(state):
    breakpoint()
    return 1.0, {"a": 1.0}
