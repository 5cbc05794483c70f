# expect: no file 'no_such_recording.csv'
robot: isac_arm
steps:
  - demonstrations:
      files: [no_such_recording.csv]
      adverbs: [[1]]
