# expect: np.exp returned an array
# why: numpy arrays from a list, many times
def reward(state):
    row = [0.5] * 4000
    arrays = [np.exp(row) for i in range(1000)]
    return 1.0, {"a": 1.0}
