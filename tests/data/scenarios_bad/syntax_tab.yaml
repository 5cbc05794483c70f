# expect: YAML syntax error
robot: isac_arm
steps:
	- keyframes: {}
