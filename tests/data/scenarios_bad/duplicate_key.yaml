# expect: duplicate key 'robot'
robot: isac_arm
seed: 0
robot: talos
steps:
  - demonstrations:
      teacher: reach
      adverbs: [[9, 30, 65], [4, 40, 69], [10, 50, 90]]
