# expect: must end in .html
robot: isac_arm
steps:
  - keyframes: {keyframes: [{time: 0}, {time: 1}]}
  - animate: {file: page.txt}
