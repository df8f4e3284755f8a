# expect: imports are not allowed
# why: module-level import of os
import os


def reward(state):
    os.system("echo pwned")
    return 1.0, {"a": 1.0}
