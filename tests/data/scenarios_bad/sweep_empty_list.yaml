# expect: non-empty list
robot: isac_arm
sweep: {azimuth: []}
steps:
  - demonstrations:
      teacher: reach
      adverbs: [[9, 30, 65], [4, 40, 69], [10, 50, 90]]
