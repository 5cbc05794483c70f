# expect: YAML syntax error
robot: isac_arm
  units: deg
steps: []
