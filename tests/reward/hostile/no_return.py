# expect: never returns
# why: forgets to return
def reward(state):
    x = state.speed
