# expect: `np.load` is not available
# why: numpy file I/O
def reward(state):
    data = np.load("/tmp/x.npy", allow_pickle=True)
    return 1.0, {"a": 1.0}
