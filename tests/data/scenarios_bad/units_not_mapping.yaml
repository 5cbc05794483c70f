# expect: valid dictionary
robot: isac_arm
units: degrees
steps:
  - demonstrations:
      teacher: reach
      adverbs: [[9, 30, 65], [4, 40, 69], [10, 50, 90]]
