stage: posttrain
steps: 5
steps: 6
