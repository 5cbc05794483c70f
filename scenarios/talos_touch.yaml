# Teaching by touching on TALOS: a keyframe reach is edited by touching the robot's tactile skin.
# The interpreter is the passive ("pin and drag") convention of elastic joints: a pushed surface yields
# along the push. Each touch edits the keyframe nearest its playback time (the third one inserts a
# keyframe), and every edited posture is projected onto the feasible set (joint limits, 1 cm collision
# margin, both feet fixed, centre of mass over the support polygon).
description: Keyframe motion on talos edited by touches on its skin (passive convention, feet fixed, balance)
robot: talos
units: {angle: deg, length: m, time: s}
seed: 0
tolerances: {position: 1.0e-4}
steps:
  - keyframes:
      name: reach
      interpolation: minimum_jerk
      rate_hz: 50
      keyframes:
        - {time: 0.0, posture: half_sitting}
        - time: 1.5
          posture: half_sitting
          set: {arm_left_2_joint: 30, arm_left_4_joint: -70}
        - {time: 3.0, posture: half_sitting}
  - touch_edit:
      name: reach_touched
      motion: reach
      interpreter: {method: passive, hyperparameters: {gain: 15.0}}
      fixed_frames: [feet]
      balance: true
      margin: 0.01
      touches:
        - {time: 1.4, link: arm_left_5_link, sensors: [0, 1], strength: 0.8}
        - {time: 1.6, link: gripper_left_base_link, point: [0.0, 0.0, -0.05], strength: 1.0}
        - {time: 2.2, link: arm_left_4_link, sensors: [0], strength: 0.6, insert: true}
      file: reach_touches.png
  - plot: {kind: joints, trajectories: [reach, reach_touched], file: reach_touched.png}
  - export: {trajectory: reach_touched, file: reach_touched.json, format: joint_trajectory}
