# expect: must be named `reward`
# why: function under another name
def compute_reward(state):
    return 1.0, {"a": 1.0}
