# A keyframe motion on TALOS, edited by hand through apply_edit and timed with TOPP-RA. The robot
# raises its right arm, waves three times and ends with its left hand resting in front of its belly.
# Edits (each one projected onto the feasible set: joint limits, collision margin, both feet fixed,
# centre of mass over the support polygon):
#   0. the wave is made higher by bending the right elbow 20 degrees more (feasible as asked);
#   1. the final pose asks for the left hand 12 cm inside the torso: the projection stops it 1 cm
#      from the torso (metrics.json lists the active collision rows).
description: Keyframe wave on talos, edited with apply_edit (feet fixed, balance) and time-optimally timed
robot: talos
units: {angle: deg, length: m, time: s}
seed: 0
tolerances: {position: 1.0e-4}
steps:
  - keyframes:
      name: wave
      interpolation: minimum_jerk
      rate_hz: 50
      keyframes:
        - {time: 0.0, posture: half_sitting}
        - time: 2.0
          posture: half_sitting
          set: {arm_right_2_joint: -100, arm_right_3_joint: -60, arm_right_4_joint: -90}
        - time: 2.6
          posture: half_sitting
          set: {arm_right_2_joint: -100, arm_right_3_joint: -30, arm_right_4_joint: -90}
        - time: 3.2
          posture: half_sitting
          set: {arm_right_2_joint: -100, arm_right_3_joint: -85, arm_right_4_joint: -90}
        - time: 3.8
          posture: half_sitting
          set: {arm_right_2_joint: -100, arm_right_3_joint: -30, arm_right_4_joint: -90}
        - time: 5.5
          posture: half_sitting
          set: {arm_left_1_joint: -25, arm_left_2_joint: 10, arm_left_4_joint: -80}
  - edit_posture:
      name: wave_edited
      motion: wave
      margin: 0.01
      fixed_frames: [feet]
      balance: true
      edits:
        - {keyframe: 1, add: {arm_right_4_joint: -20}}
        - {keyframe: 5, set: {arm_left_1_joint: -40, arm_left_2_joint: 0, arm_left_3_joint: -60, arm_left_4_joint: -110}}
  - time: {name: wave_timed, input: wave_edited, mode: keep_timing, velocity_scale: 0.8, acceleration_scale: 0.8, rate_hz: 50}
  - plot: {kind: joints, trajectories: [wave_timed], file: wave_timed.png}
  - plot: {kind: joints, trajectories: [wave, wave_edited], file: wave_edits.png}
  - export: {trajectory: wave_timed, file: wave_timed.json, format: joint_trajectory}
  - animate: {trajectory: wave_timed, file: wave.html}
