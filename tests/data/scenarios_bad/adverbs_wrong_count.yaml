# expect: reach takes 3 adverb(s)
robot: isac_arm
steps:
  - demonstrations:
      teacher: reach
      adverbs: [[9, 30, 65], [4, 40]]
