# expect: while loops are not allowed
# why: infinite loop
def reward(state):
    while True:
        pass
    return 1.0, {"a": 1.0}
