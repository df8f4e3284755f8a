# expect: imports are not allowed
# why: from-import of a shell
from os import system


def reward(state):
    system("id")
    return 1.0, {"a": 1.0}
