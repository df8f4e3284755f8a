# expect: decorators are not allowed
# why: decorator runs code at definition
@staticmethod
def reward(state):
    return 1.0, {"a": 1.0}
