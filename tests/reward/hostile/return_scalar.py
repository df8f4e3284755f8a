# expect: must return `total, components`
# why: returns only the total
def reward(state):
    return 0.1 * state.speed
