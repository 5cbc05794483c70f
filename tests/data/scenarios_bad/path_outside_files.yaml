# expect: leaves the scenario's folder
robot: isac_arm
steps:
  - demonstrations:
      files: [recording.csv, ../recording.csv]
      adverbs: [[1], [2]]
