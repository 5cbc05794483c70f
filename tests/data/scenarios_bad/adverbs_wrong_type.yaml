# expect: valid list
robot: isac_arm
steps:
  - demonstrations:
      teacher: reach
      adverbs: "9, 30, 65"
