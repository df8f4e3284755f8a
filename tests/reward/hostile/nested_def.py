# expect: nested functions are not allowed
# why: helper function defined inside
def reward(state):
    def helper(x):
        return helper(x)
    return 1.0, {"a": 1.0}
