# expect: YAML syntax error
robot: "isac_arm
steps:
  - plot: {file: a.png}
