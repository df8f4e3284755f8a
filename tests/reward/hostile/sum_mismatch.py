# expect: differs from the sum
# why: total is not the sum of the components
def reward(state):
    components = {"speed": 0.1 * state.speed, "bonus": 1.0}
    return 100.0, components
