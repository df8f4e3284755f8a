# expect: with is not allowed
# why: context manager writing a file
def reward(state):
    with open("/tmp/x", "w") as f:
        f.write("x")
    return 1.0, {"a": 1.0}
