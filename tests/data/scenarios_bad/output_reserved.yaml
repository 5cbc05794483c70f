# expect: written by every run
robot: isac_arm
steps:
  - keyframes: {keyframes: [{time: 0}, {time: 1}]}
  - export: {file: trajectories/keyframes.csv}
