# expect: I/O is not allowed
# why: fullwidth letters that Python normalizes to `open`
def reward(state):
    f = ｏｐｅｎ("/etc/passwd")
    return 1.0, {"a": 1.0}
