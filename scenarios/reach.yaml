# Reach (thesis ch. IV, Table 2): the simulated teacher guides isac_arm from rest to the six points of
# Appendix A; the verb generates a reach to an Appendix A point (compared with that example, as in
# Table 2) and to a new point inside the examples, which is then timed with TOPP-RA, plotted and animated.
description: Reach verb on isac_arm from the thesis Appendix A examples
robot: isac_arm
units: {angle: deg, length: in, time: s}   # the thesis' units: adverbs in inches and degrees
seed: 0
tolerances: {position: 1.0e-4, time: 1.0e-6}   # deg (1.7e-6 rad), s
steps:
  - demonstrations:
      name: examples
      teacher: reach
      adverbs:            # range (in), elevation (in), azimuth (deg): Appendix A
        - [9, 30, 65]
        - [4, 40, 69]
        - [10, 50, 90]
        - [5, 35, 121]
        - [0, 30, 159]
        - [17, 40, 114]
  - fit_verb: {name: reach, kernel: gaussian, mode: thesis, num_points: 200}
  - generate: {name: reach_example_2, adverbs: [4, 40, 69], rate_hz: 50}
  - generate: {name: reach_new, adverbs: [8, 40, 85], rate_hz: 50}
  - time: {name: reach_new_timed, input: reach_new, rate_hz: 50, grid_points: 400}
  - plot: {kind: examples, trajectories: [reach_new, reach_example_2], file: reach_vs_examples.png}
  - plot: {kind: centroid, file: reach_centroids.png}
  - plot: {kind: joints, trajectories: [reach_new_timed], file: reach_timed.png}
  - export: {trajectory: reach_new_timed, file: reach_new_timed.json, format: joint_trajectory}
  - animate: {trajectory: reach_new_timed, file: reach.html}
