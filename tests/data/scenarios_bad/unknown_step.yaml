# expect: unknown step type 'dance'
robot: isac_arm
steps:
  - demonstrations:
      teacher: reach
      adverbs: [[9, 30, 65], [4, 40, 69], [10, 50, 90]]
  - dance: {style: tango}
