# expect: at least 1 item
robot: isac_arm
steps: []
