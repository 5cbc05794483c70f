# expect: fault
robot: panda
steps:
  - klinokinesis: {application: mobile, fault: flat_tyre}
