# expect: keyframe times must increase
robot: isac_arm
steps:
  - keyframes:
      keyframes:
        - {time: 0}
        - {time: 2}
        - {time: 1}
