# SPDX-License-Identifier: BSD-3-Clause
# Stage III: robot post-training with the FK loss, miniature size (docs/trainer.md, key by key).
# Reference: WB-WAM training/configs/wb_task/_base/posttrain.yaml (+ train.yaml, wb.yaml,
# model/wbwam_optional_idm.yaml). Sizes (steps, batch, intervals) and lr are miniature.
stage: posttrain
steps: 800                  # reference: 50 epochs of one task's robot archive
batch_size: 16              # reference: 16 per GPU
seed: 42
checkpoint_interval: 200    # reference save_every: 1000
log_interval: 20            # reference log_every: 10
optimizer:
  lr: 1.0e-3                # reference 1.0e-4; miniature model: 1e-3
  betas: [0.9, 0.95]
  eps: 1.0e-8
  weight_decay: 1.0e-2
  decay_only_matrices: true
  grad_clip: 1.0
schedule:
  warmup_fraction: 0.05
  lr_floor: 0.01
flow:
  time_sampler: shifted
  shift: 5.0
  logit_m: 0.0              # logit-normal sampler only (not the reference's)
  logit_s: 1.0
  loss_weight: gaussian_bump
loss:
  lambda_video: 1.0
  lambda_action: 1.0
  p_all_video: 0.5
  teacher_forcing: true
  p_noise_cond: 0.5
fk_loss:
  enabled: true             # fk_link_loss.enabled
  lambda: 1.0
  weight: 0.05              # fk_link_loss.weight
  position_scale: 0.3       # [m]
  orientation_weight: 1.0
  orientation_scale: 0.4    # [rad]
  group_weights: {upper: 1.0, lower: 1.0, torso: 1.0}
stats:
  mode: q01/q99
  stepwise: true
  downsample_rate: 1        # posttrain stats_downsample_rate
eval:
  denoise_steps: 20
  samples: 8
  seed: 42
  success_threshold_mm: 50.0
  executed_steps: 20
  interval: 0               # reference eval_every: 500 (validation loss); the task-suite evaluation runs at the end
sources:
  robot: 1.0                # the one archive ("real"), weight 1.0
