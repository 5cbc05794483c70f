# expect: application 'arm' needs 'frame'
robot: panda
steps:
  - klinokinesis: {application: arm, targets: [[0.1, 0.0, 0.0]]}
