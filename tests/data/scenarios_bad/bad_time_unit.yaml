# expect: 's', 'ms' or 'min'
robot: isac_arm
units:
  angle: deg
  time: hours
steps:
  - demonstrations:
      teacher: reach
      adverbs: [[9, 30, 65], [4, 40, 69], [10, 50, 90]]
