# expect: AsyncFunctionDef
# why: async def instead of def
async def reward(state):
    return 1.0, {"a": 1.0}
