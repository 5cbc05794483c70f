# expect: YAML syntax error
robot: isac_arm
steps: [
  {generate: {adverbs: [1, 2, 3]}}
