# expect: missing required key 'steps'
robot: isac_arm
seed: 1
