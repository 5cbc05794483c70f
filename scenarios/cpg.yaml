# Hopf CPGs (slides, part 1 "System setup", "Collision prevention: enclosing convex polyhedra"; part 2
# "Applications — humanoid robot"): g1's arms swing mirror-symmetrically from a chain of four
# oscillators (phase-biased coupling to the wanted phases),
# adducted far enough to reach the torso, and the projection keeps the cycle collision-free and closed;
# then klinokinesis tunes the eight-oscillator crawling CPG on the forward speed in MuJoCo (a short
# budget and horizon here; benchmarks/cpg.py runs the full one against CMA-ES).
description: Hopf CPG arm swing made collision-free, and a crawling CPG tuned by klinokinesis in MuJoCo
robot: g1
units: {angle: rad, length: m, time: s}
seed: 1
tolerances: {position: 1.0e-6}
steps:
  - cpg:
      name: arm_swing
      structure: chain
      joints: [left_shoulder_roll_joint, right_shoulder_roll_joint, left_shoulder_pitch_joint, right_shoulder_pitch_joint]
      coupling: 1.0
      phases: [0.0, 3.14159265, 0.0, 3.14159265]  # rolls in anti-phase on mirrored axes: mirror-symmetric arms
      frequency: 1.0
      offsets: [0.1, -0.1, -0.3, -0.3]
      amplitudes: [0.45, 0.45, 0.4, 0.4]
      rate: 30
      settle: 3.0
      cycles: 2
      margin: 0.01
      plot: arm_swing_oscillators.png
      plot_joints: arm_swing_projection.png
  - tune_cpg:
      name: crawl
      objective: crawling
      tuner: klinokinesis
      budget: 6
      horizon: 1.0
      settle: 0.3
      plot: crawl_tuning.png
      animation: crawl.html
