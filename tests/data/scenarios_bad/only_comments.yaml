# expect: empty scenario
# nothing but a comment
# and another
