# expect: yield is not allowed
# why: reward as a generator
def reward(state):
    yield 1.0, {"a": 1.0}
