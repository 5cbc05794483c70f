# expect: absolute path
robot: isac_arm
steps:
  - demonstrations:
      files: [/etc/recording.csv]
      adverbs: [[1]]
