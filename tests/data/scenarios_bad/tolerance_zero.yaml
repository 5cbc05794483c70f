# expect: greater than 0
robot: isac_arm
tolerances: {position: 0}
steps:
  - demonstrations:
      teacher: reach
      adverbs: [[9, 30, 65], [4, 40, 69], [10, 50, 90]]
