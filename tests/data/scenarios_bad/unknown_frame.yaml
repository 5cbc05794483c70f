# expect: has no frame 'left_foot'
robot: isac_arm
steps:
  - keyframes: {keyframes: [{time: 0}, {time: 1}]}
  - edit_posture: {fixed_frames: [left_foot], edits: [{keyframe: 1, add: {right_elbow: 10}}]}
