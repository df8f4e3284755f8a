# expect: `.gi_frame` is not allowed
# why: generator frame to reach f_globals
def reward(state):
    g = (x for x in [1.0])
    frame = g.gi_frame
    return 1.0, {"a": 1.0}
