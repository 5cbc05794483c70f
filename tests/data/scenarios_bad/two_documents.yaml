# expect: YAML syntax error
robot: isac_arm
---
robot: talos
