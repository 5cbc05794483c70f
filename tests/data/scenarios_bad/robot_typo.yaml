# expect: did you mean 'talos'
robot: tallos
steps:
  - keyframes: {keyframes: [{time: 0}, {time: 1}]}
