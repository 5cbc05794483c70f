# A parameter sweep: the reach verb of reach.yaml evaluated on a 2 x 2 grid of adverbs (range and
# azimuth at a fixed elevation). Every grid point is one run (kinesynth run --jobs N runs them in
# parallel) with its own results folder, and check compares each with its own goldens.
description: Reach verb on isac_arm over a grid of adverbs
robot: isac_arm
units: {angle: deg, length: in, time: s}
seed: 0
tolerances: {position: 1.0e-4}
sweep:
  range: [5, 10]
  azimuth: [85, 110]
golden: [reach, reach_timed]
steps:
  - demonstrations:
      teacher: reach
      adverbs: [[9, 30, 65], [4, 40, 69], [10, 50, 90], [5, 35, 121], [0, 30, 159], [17, 40, 114]]
  - fit_verb: {name: reach_verb, num_points: 200}
  - generate: {name: reach, adverbs: ["${range}", 40, "${azimuth}"], rate_hz: 50, truth: true}
  - time: {name: reach_timed, input: reach, rate_hz: 50, grid_points: 400}
  - plot: {kind: examples, trajectories: [reach, reach_truth], file: "reach_${range}in_${azimuth}deg.png"}
