# expect: integer product
# why: repeated squaring of a big int
def reward(state):
    x = 10**300
    for i in range(40):
        x = x * x
    return 1.0, {"a": 1.0}
