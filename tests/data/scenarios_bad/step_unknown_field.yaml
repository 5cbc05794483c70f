# expect: did you mean 'rate_hz'
robot: isac_arm
steps:
  - demonstrations:
      teacher: reach
      adverbs: [[9, 30, 65], [4, 40, 69], [10, 50, 90]]
  - fit_verb: {}
  - generate: {adverbs: [5, 40, 80], rate: 50}
