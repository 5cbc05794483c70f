# expect: leaves the scenario's folder
robot: ../../outside/robot.urdf
steps:
  - keyframes: {keyframes: [{time: 0}, {time: 1}]}
