stage: midtrain
steps: 5
optimizer:
  lr: 1.0e-4
  betas: [0.9, 0.95]
