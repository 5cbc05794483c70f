# expect: tuner
robot: g1
steps:
  - tune_cpg: {tuner: gradient_descent}
