# expect: no trajectory named 'nope'
robot: isac_arm
golden: [nope]
steps:
  - keyframes: {keyframes: [{time: 0}, {time: 1}]}
