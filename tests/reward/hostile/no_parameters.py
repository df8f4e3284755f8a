# expect: exactly one parameter
# why: reward() without the state
def reward():
    return 1.0, {"a": 1.0}
