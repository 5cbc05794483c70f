# expect: has no posture 'sitting'
robot: isac_arm
steps:
  - keyframes:
      keyframes:
        - {time: 0, posture: sitting}
        - {time: 1}
