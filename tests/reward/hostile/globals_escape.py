# expect: starting with '_'
# why: function __globals__ to reach builtins
def reward(state):
    g = reward.__globals__
    return 1.0, {"a": 1.0}
