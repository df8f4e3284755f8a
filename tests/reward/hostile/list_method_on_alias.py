# expect: attribute `.keys` of a list is not accessible
# why: a dict method called on a list
def reward(state):
    m = [1.0]
    k = m.keys()
    return 1.0, {"a": 1.0}
