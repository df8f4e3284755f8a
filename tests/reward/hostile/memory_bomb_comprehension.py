# expect: loop iterations / built elements
# why: 5000 lists of 5000 floats
def reward(state):
    grid = [[0.0] * 5000 for i in range(5000)]
    return 1.0, {"a": 1.0}
