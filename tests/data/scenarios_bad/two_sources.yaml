# expect: exactly one source
robot: isac_arm
steps:
  - demonstrations:
      teacher: reach
      adverbs: [[9, 30, 65]]
      examples:
        - adverbs: [1]
          keyframes: [{time: 0}, {time: 1}]
