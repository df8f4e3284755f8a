# expect: between 1 and 32
# why: hundreds of components
def reward(state):
    components = {"c" + str(i): 0.0 for i in range(500)}  # 500 names
    return 0.0, components
