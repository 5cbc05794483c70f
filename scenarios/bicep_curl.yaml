# Bicep curl (thesis ch. IV, Table 5): the adverb is the number of curls. Examples of 1 to 5 curls
# have 3 to 7 keytimes: no two share a structure, so the segmentation keeps one example (the 5-curl
# one) and the verb cannot generalise: asked for 2 curls it curls 5 times. This is the failure the
# thesis predicts ("the number of KeyTimes must be the same"); metrics.json shows it as the dropped
# examples and the large RMS against the teacher's true 2-curl motion.
description: Bicep-curl verb on isac_arm, the repetition count as adverb (the thesis' failure case)
robot: isac_arm
seed: 0
tolerances: {position: 1.0e-6}
steps:
  - demonstrations:
      teacher: bicep_curl
      adverbs: [[1], [2], [3], [4], [5]]
  - fit_verb: {name: bicep_curl, num_points: 300}
  - generate: {name: curl_2, adverbs: [2], rate_hz: 50, truth: true}
  - plot: {kind: examples, trajectories: [curl_2, curl_2_truth], file: curl_vs_examples.png}
  - plot: {kind: centroid, file: curl_centroids.png}
