# expect: a scenario is a mapping
just some text
