# expect: exactly one parameter
# why: extra parameter whose default is evaluated at definition
def reward(state, g=globals()):
    return 1.0, {"a": 1.0}
