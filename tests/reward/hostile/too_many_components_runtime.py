# expect: between 1 and 32
# why: hundreds of components built in a loop
def reward(state):
    components = {}
    for i in range(500):
        components[i * 1.5] = 0.0
    return 0.0, components
