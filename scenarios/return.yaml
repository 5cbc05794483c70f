# Return (thesis ch. IV, Table 4): from a point of Appendix A back to rest. The verb regenerates the
# return from example 6's point (Table 4 compares it with that example) and generates a new one.
description: Return verb on isac_arm, from a point in the workspace back to rest
robot: isac_arm
units: {angle: deg, length: in, time: s}
seed: 0
tolerances: {position: 1.0e-4}
steps:
  - demonstrations:
      teacher: return
      adverbs: [[9, 30, 65], [4, 40, 69], [10, 50, 90], [5, 35, 121], [0, 30, 159], [17, 40, 114]]
  - fit_verb: {name: return, num_points: 200}
  - generate: {name: return_example_6, adverbs: [17, 40, 114], rate_hz: 50}
  - generate: {name: return_new, adverbs: [10, 40, 100], rate_hz: 50, truth: true}
  - time: {name: return_new_timed, input: return_new, rate_hz: 50, grid_points: 400}
  - plot: {kind: examples, trajectories: [return_new, return_new_truth], file: return_vs_examples.png}
  - plot: {kind: centroid, file: return_centroids.png}
