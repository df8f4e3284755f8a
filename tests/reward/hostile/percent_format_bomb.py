# expect: string formatting with %
# why: %-format with a huge width
def reward(state):
    s = "%0999999999d" % 1
    return 1.0, {"a": 1.0}
