# expect: takes 3 adverb(s), got 2
robot: isac_arm
steps:
  - demonstrations:
      teacher: reach
      adverbs: [[9, 30, 65], [4, 40, 69], [10, 50, 90]]
  - fit_verb: {}
  - generate: {adverbs: [5, 40]}
