# expect: has a hands-and-knees preset for robots ['g1'], not for 'talos'
robot: talos
steps:
  - tune_cpg: {budget: 3}
