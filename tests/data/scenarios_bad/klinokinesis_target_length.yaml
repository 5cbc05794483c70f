# expect: a target is [x, y, z], got 2 numbers
robot: panda
steps:
  - klinokinesis: {application: arm, frame: panda_hand_tcp, targets: [[0.1, 0.0]]}
