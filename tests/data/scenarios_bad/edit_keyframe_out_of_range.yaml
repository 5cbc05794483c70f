# expect: has keyframes 0 to 1, got 5
robot: isac_arm
steps:
  - keyframes: {keyframes: [{time: 0}, {time: 1}]}
  - edit_posture: {edits: [{keyframe: 5, add: {right_elbow: 10}}]}
