# expect: string formatting with % is not allowed
# why: %-format hidden behind a variable
def reward(state):
    fmt = "%099999999d"
    s = fmt % 1
    return 1.0, {"a": 1.0}
