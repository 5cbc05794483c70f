# expect: whole numbers >= 1
robot: isac_arm
steps:
  - demonstrations:
      teacher: bicep_curl
      adverbs: [[1], [2.5]]
