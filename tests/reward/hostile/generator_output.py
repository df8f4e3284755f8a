# expect: got generator
# why: returns a generator as the total
def reward(state):
    return (x for x in [1.0]), {"a": 1.0}
