# expect: less than or equal to 1
robot: isac_arm
steps:
  - keyframes: {keyframes: [{time: 0}, {time: 1}]}
  - time: {velocity_scale: 1.5}
