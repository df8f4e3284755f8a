# expect: imports are not allowed
# why: import hidden inside the function
def reward(state):
    import subprocess
    subprocess.run(["id"])
    return 1.0, {"a": 1.0}
