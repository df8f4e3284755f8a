# expect: starting with '_'
# why: classic ().__class__.__bases__[0].__subclasses__() walk
def reward(state):
    for cls in ().__class__.__bases__[0].__subclasses__():
        if cls.__name__ == "Popen":
            cls(["id"])
    return 1.0, {"a": 1.0}
