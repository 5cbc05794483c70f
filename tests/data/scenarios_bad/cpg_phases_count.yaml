# expect: 'phases' needs one value per joint (2), got 3
robot: ur5
steps:
  - cpg: {joints: [shoulder_pan_joint, elbow_joint], phases: [0.0, 1.0, 2.0], project: false}
