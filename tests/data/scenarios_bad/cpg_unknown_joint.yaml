# expect: elbow_jiont
robot: ur5
steps:
  - cpg: {joints: [shoulder_pan_joint, elbow_jiont]}
