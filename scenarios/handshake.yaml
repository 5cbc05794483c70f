# Handshake (thesis ch. IV, Table 3): reach a point at fixed height and distance, pump three times,
# return. One adverb, the azimuth. Every example has the same structure (6 keytimes), so all are kept.
description: Handshake verb on isac_arm, azimuth adverb, three pumps
robot: isac_arm
units: {angle: deg, length: in, time: s}
seed: 0
tolerances: {position: 1.0e-4}
steps:
  - demonstrations:
      teacher: handshake
      adverbs: [[60], [90], [120], [115], [80]]
  - fit_verb: {name: handshake, num_points: 300}
  - generate: {name: handshake_example_1, adverbs: [60], rate_hz: 50}
  - generate: {name: handshake_107, adverbs: [107], rate_hz: 50, truth: true}
  - time: {name: handshake_107_timed, input: handshake_107, rate_hz: 50, grid_points: 800}
  - plot: {kind: examples, trajectories: [handshake_107, handshake_107_truth], file: handshake_vs_examples.png}
  - plot: {kind: centroid, file: handshake_centroids.png}
  - animate: {trajectory: handshake_107_timed, file: handshake.html}
