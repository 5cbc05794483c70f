# expect: 'm', 'cm', 'mm', 'in' or 'ft'
robot: isac_arm
units: {length: furlong}
steps:
  - demonstrations:
      teacher: reach
      adverbs: [[9, 30, 65], [4, 40, 69], [10, 50, 90]]
