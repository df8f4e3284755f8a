# expect: CPU-time limit|ms per call|wall-clock
# why: 10 million comparisons per call inside the work budget
# inprocess: skip (burns seconds of CPU by design; only the dry run's limits stop it)
def reward(state):
    row = [0.5] * 4000
    n = 0.0
    for i in range(2500):
        n = n + row.count(0.25)
    return 1.0, {"a": 1.0}
