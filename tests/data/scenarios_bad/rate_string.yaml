# expect: valid number
robot: isac_arm
steps:
  - demonstrations:
      teacher: reach
      adverbs: [[9, 30, 65], [4, 40, 69], [10, 50, 90]]
  - fit_verb: {}
  - generate: {adverbs: [5, 40, 80], rate_hz: fast}
