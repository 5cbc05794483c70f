# expect: greater than or equal to 0
robot: isac_arm
seed: -1
steps:
  - demonstrations:
      teacher: reach
      adverbs: [[9, 30, 65], [4, 40, 69], [10, 50, 90]]
