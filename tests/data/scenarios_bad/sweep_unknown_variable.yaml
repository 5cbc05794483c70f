# expect: unknown sweep variable 'azimut'
robot: isac_arm
sweep: {azimuth: [80, 100]}
steps:
  - demonstrations:
      teacher: reach
      adverbs: [[9, 30, 65], [4, 40, 69], [10, 50, 90]]
  - fit_verb: {}
  - generate: {adverbs: [5, 40, "${azimut}"]}
