# expect: integer product
# why: an int from int()/math.floor squared until it is enormous
def reward(state):
    x = int(1e300) + math.floor(1e300)
    for i in range(40):
        x = x * x
    return 1.0, {"a": 1.0}
