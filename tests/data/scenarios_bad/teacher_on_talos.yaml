# expect: demonstrates on 'isac_arm'
robot: talos
steps:
  - demonstrations:
      teacher: reach
      adverbs: [[9, 30, 65], [4, 40, 69], [10, 50, 90]]
