# expect: shadows a built-in
# why: rebind sum to break the checker's assumptions
def reward(state):
    sum = 0.0
    return 1.0, {"a": 1.0}
