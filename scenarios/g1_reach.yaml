# A two-arm reach verb on the Unitree G1, from examples a motion designer gives as keyframes. Each
# example starts standing, lifts both arms forward to an elevation and spreads them sideways, and holds:
# its adverbs are that elevation (shoulder pitch) and spread (shoulder roll), in degrees. Larger
# reaches take longer. The keyframes are the keytimes (fit_verb keytimes: keyframes), so every example
# has the same structure. The verb generates a reach between the examples, which is then timed.
description: Two-arm reach verb on g1 from keyframe examples (adverbs elevation and spread)
robot: g1
units: {angle: deg, length: m, time: s}
seed: 0
tolerances: {position: 1.0e-4}
steps:
  - demonstrations:
      name: reaches
      adverb_units: [angle, angle]
      interpolation: minimum_jerk
      rate_hz: 50
      examples:
        - adverbs: [20, 0]
          keyframes:
            - {time: 0.0, posture: standing}
            - {time: 1.17, set: {left_shoulder_pitch_joint: -20, right_shoulder_pitch_joint: -20, left_shoulder_roll_joint: 0, right_shoulder_roll_joint: 0, left_elbow_joint: -6.0, right_elbow_joint: -6.0}}
            - {time: 1.67, set: {left_shoulder_pitch_joint: -20, right_shoulder_pitch_joint: -20, left_shoulder_roll_joint: 0, right_shoulder_roll_joint: 0, left_elbow_joint: -6.0, right_elbow_joint: -6.0}}
        - adverbs: [20, 30]
          keyframes:
            - {time: 0.0, posture: standing}
            - {time: 1.17, set: {left_shoulder_pitch_joint: -20, right_shoulder_pitch_joint: -20, left_shoulder_roll_joint: 30, right_shoulder_roll_joint: -30, left_elbow_joint: -6.0, right_elbow_joint: -6.0}}
            - {time: 1.67, set: {left_shoulder_pitch_joint: -20, right_shoulder_pitch_joint: -20, left_shoulder_roll_joint: 30, right_shoulder_roll_joint: -30, left_elbow_joint: -6.0, right_elbow_joint: -6.0}}
        - adverbs: [60, 0]
          keyframes:
            - {time: 0.0, posture: standing}
            - {time: 1.5, set: {left_shoulder_pitch_joint: -60, right_shoulder_pitch_joint: -60, left_shoulder_roll_joint: 0, right_shoulder_roll_joint: 0, left_elbow_joint: -18.0, right_elbow_joint: -18.0}}
            - {time: 2.0, set: {left_shoulder_pitch_joint: -60, right_shoulder_pitch_joint: -60, left_shoulder_roll_joint: 0, right_shoulder_roll_joint: 0, left_elbow_joint: -18.0, right_elbow_joint: -18.0}}
        - adverbs: [60, 30]
          keyframes:
            - {time: 0.0, posture: standing}
            - {time: 1.5, set: {left_shoulder_pitch_joint: -60, right_shoulder_pitch_joint: -60, left_shoulder_roll_joint: 30, right_shoulder_roll_joint: -30, left_elbow_joint: -18.0, right_elbow_joint: -18.0}}
            - {time: 2.0, set: {left_shoulder_pitch_joint: -60, right_shoulder_pitch_joint: -60, left_shoulder_roll_joint: 30, right_shoulder_roll_joint: -30, left_elbow_joint: -18.0, right_elbow_joint: -18.0}}
        - adverbs: [100, 0]
          keyframes:
            - {time: 0.0, posture: standing}
            - {time: 1.83, set: {left_shoulder_pitch_joint: -100, right_shoulder_pitch_joint: -100, left_shoulder_roll_joint: 0, right_shoulder_roll_joint: 0, left_elbow_joint: -30.0, right_elbow_joint: -30.0}}
            - {time: 2.33, set: {left_shoulder_pitch_joint: -100, right_shoulder_pitch_joint: -100, left_shoulder_roll_joint: 0, right_shoulder_roll_joint: 0, left_elbow_joint: -30.0, right_elbow_joint: -30.0}}
        - adverbs: [100, 30]
          keyframes:
            - {time: 0.0, posture: standing}
            - {time: 1.83, set: {left_shoulder_pitch_joint: -100, right_shoulder_pitch_joint: -100, left_shoulder_roll_joint: 30, right_shoulder_roll_joint: -30, left_elbow_joint: -30.0, right_elbow_joint: -30.0}}
            - {time: 2.33, set: {left_shoulder_pitch_joint: -100, right_shoulder_pitch_joint: -100, left_shoulder_roll_joint: 30, right_shoulder_roll_joint: -30, left_elbow_joint: -30.0, right_elbow_joint: -30.0}}
  - fit_verb: {name: two_arm_reach, keytimes: keyframes, num_points: 200}
  - generate: {name: reach_80_15, adverbs: [80, 15], rate_hz: 50}
  - time: {name: reach_80_15_timed, input: reach_80_15, mode: keep_timing, velocity_scale: 0.5, acceleration_scale: 0.5, rate_hz: 50}
  - plot: {kind: examples, trajectories: [reach_80_15], file: reach_vs_examples.png}
  - plot: {kind: joints, trajectories: [reach_80_15_timed], file: reach_timed.png}
  - animate: {trajectory: reach_80_15_timed, file: reach.html}
