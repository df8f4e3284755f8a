# expect: round\(x, ndigits\)
# why: round with a huge ndigits
def reward(state):
    x = round(10**300, -10**9)
    return 1.0, {"a": 1.0}
