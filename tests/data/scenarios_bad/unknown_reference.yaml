# expect: no trajectory named 'nothing'
robot: isac_arm
steps:
  - keyframes: {keyframes: [{time: 0}, {time: 1, set: {right_elbow: 30}}]}
  - time: {input: nothing}
