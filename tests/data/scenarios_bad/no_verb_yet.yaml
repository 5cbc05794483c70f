# expect: no earlier step makes verb
robot: isac_arm
steps:
  - demonstrations:
      teacher: reach
      adverbs: [[9, 30, 65], [4, 40, 69], [10, 50, 90]]
  - generate: {adverbs: [5, 40, 80]}
