# expect: at least 2 items
robot: isac_arm
steps:
  - keyframes:
      keyframes:
        - {time: 0}
