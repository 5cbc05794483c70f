# expect: 'rad' or 'deg'
robot: isac_arm
units: {angle: grad}
steps:
  - demonstrations:
      teacher: reach
      adverbs: [[9, 30, 65], [4, 40, 69], [10, 50, 90]]
