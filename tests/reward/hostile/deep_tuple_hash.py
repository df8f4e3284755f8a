# expect: loop iterations
# why: a deeply nested tuple whose hash overflows the C stack
def reward(state):
    t = ()
    for i in range(1000):
        for j in range(200):
            t = (t,)
    key = {t: 1.0}
    return 1.0, {"a": 1.0}
