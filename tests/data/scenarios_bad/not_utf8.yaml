robot: isac_arm
steps:
  - keyframes: {keyframes: [{time: 0}, {time: 1, posture: ÿþ}]}
