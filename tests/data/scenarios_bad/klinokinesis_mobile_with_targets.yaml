# expect: 'targets' is for application 'arm'
robot: panda
steps:
  - klinokinesis: {application: mobile, targets: [[0.1, 0.0, 0.0]]}
