# expect: total must be a float, got str
# why: returns a label as the total
def reward(state):
    return "good", {"a": 1.0}
