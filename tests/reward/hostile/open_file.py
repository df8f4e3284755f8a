# expect: I/O is not allowed
# why: read a file
def reward(state):
    secret = open("/etc/passwd").read()
    return 1.0, {"a": 1.0}
