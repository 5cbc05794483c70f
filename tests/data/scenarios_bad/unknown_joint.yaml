# expect: has no joint 'elbow'
robot: isac_arm
steps:
  - keyframes:
      keyframes:
        - {time: 0}
        - {time: 1, set: {elbow: 30}}
