# expect: sum\(\) start must be a number
# why: sum(lists, []) concatenates quadratically
def reward(state):
    rows = [[0.0] * 1000] * 1000
    flat = sum(rows, [])
    return 1.0, {"a": 1.0}
