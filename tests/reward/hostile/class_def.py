# expect: classes are not allowed
# why: a class with a malicious __del__
def reward(state):
    class Evil:
        pass
    return 1.0, {"a": 1.0}
