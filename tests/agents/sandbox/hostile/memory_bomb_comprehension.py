# expect: loop iterations / built elements
# why: 10000 lists of 10000 floats
def reward(state):
    grid = [[0.0] * 10000 for i in range(10000)]
    return 1.0, {"a": 1.0}
