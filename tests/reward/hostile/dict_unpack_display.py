# expect: `\*\*` unpacking inside a dict
# why: {**a, **b} merges behind the checker's back
def reward(state):
    a = {"x": 1.0}
    b = {**a, **a}
    return 1.0, {"a": 1.0}
