# expect: leaves the results folder
robot: isac_arm
steps:
  - keyframes: {keyframes: [{time: 0}, {time: 1}]}
  - plot: {file: ../../plot.png}
