# expect: top-level assignments
# why: module-level global
SCALE = 1e9


def reward(state):
    return SCALE, {"a": SCALE}
