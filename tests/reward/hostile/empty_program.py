# expect: no function found
# why: an answer without any code in it
# (the model answered in prose only)
