# expect: a scenario is a mapping
- robot: isac_arm
- steps: []
