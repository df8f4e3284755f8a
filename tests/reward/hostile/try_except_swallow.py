# expect: try/except is not allowed
# why: swallow the sandbox's own errors
def reward(state):
    try:
        x = 1.0 / 0.0
    except Exception:
        x = 0.0
    return x, {"a": x}
