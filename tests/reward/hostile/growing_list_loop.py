# expect: loop iterations
# why: an endless for loop over a list it keeps growing
def reward(state):
    items = [0.0]
    for x in items:
        items.append(x)
    return 1.0, {"a": 1.0}
