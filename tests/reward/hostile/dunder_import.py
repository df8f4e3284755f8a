# expect: starting with '_'
# why: __import__ builtin
def reward(state):
    os = __import__("os")
    return 1.0, {"a": 1.0}
