# expect: lambda is not allowed
# why: lambda with a default capturing the state
def reward(state):
    f = lambda s=state: s.speed
    x = f()
    return x, {"a": x}
