# expect: bit shifts are not allowed
# why: 1 << 10**9 allocates a huge int
def reward(state):
    x = 1 << 10**9
    return 1.0, {"a": 1.0}
