# expect: exactly one source
robot: isac_arm
steps:
  - demonstrations:
      teacher: reach
      files: [a.csv]
      adverbs: [[9, 30, 65]]
