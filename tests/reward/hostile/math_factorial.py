# expect: `math.factorial` is not available
# why: CPU bomb through math.factorial
def reward(state):
    x = math.factorial(10**7)
    return 1.0, {"a": 1.0}
