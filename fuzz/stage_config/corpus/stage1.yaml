# SPDX-License-Identifier: BSD-3-Clause
# Stage I: heterogeneous pre-training, miniature size (docs/trainer.md, key by key).
# The reference releases no Stage I preset (flow-matching.md §b.10); this one takes the mid-training
# values and the paper's 3:1:1 source mixture. Sizes (steps, batch, intervals) and lr are miniature.
stage: pretrain
steps: 400                  # reference: epochs over the pool (no released preset)
batch_size: 16              # reference midtrain: 24 per GPU
seed: 42                    # train.yaml seed
checkpoint_interval: 200    # reference midtrain save_every: 5000
log_interval: 20            # reference midtrain log_every: 50
optimizer:
  lr: 1.0e-3                # reference 1.0e-4 (a 6 B-parameter model); miniature model: 1e-3
  betas: [0.9, 0.95]        # §b.10
  eps: 1.0e-8               # PyTorch AdamW default
  weight_decay: 1.0e-2      # midtrain.yaml
  decay_only_matrices: true # no decay on 1-D parameters
  grad_clip: 1.0            # max_grad_norm
schedule:
  warmup_fraction: 0.05     # §b.10: warm-up over 5 % of the steps
  lr_floor: 0.01            # §b.10: cosine to 0.01 · lr
flow:
  time_sampler: shifted     # §b.1: u ~ U(0,1), sigma = phi_s(u)
  shift: 5.0
  logit_m: 0.0              # logit-normal sampler only (not the reference's)
  logit_s: 1.0                # train_shift
  loss_weight: gaussian_bump
loss:
  lambda_video: 1.0
  lambda_action: 1.0        # loss.lambda_action
  p_all_video: 0.5          # action_idm_prob
  teacher_forcing: true     # the conditioning branch is always used (§b.10)
  p_noise_cond: 0.5         # video_cond_noise_prob
fk_loss:
  enabled: false            # the FK loss is a post-training term
  lambda: 1.0
  weight: 0.05
  position_scale: 0.3
  orientation_weight: 1.0
  orientation_scale: 0.4
  group_weights: {upper: 1.0, lower: 1.0, torso: 1.0}
stats:
  mode: q01/q99             # norm_default_mode
  stepwise: true            # use_stepwise_action_norm
  downsample_rate: 10       # stats_downsample_rate (midtrain)
eval:
  denoise_steps: 20         # deployment: 20 Euler steps (training-time eval: 10)
  samples: 8
  seed: 42                  # deploy.yaml fixed noise
  success_threshold_mm: 50.0
  executed_steps: 20
  interval: 0               # midtrain eval_every: 0
sources:                    # the paper's 3:1:1 (not in any released config), normalised by the sampler
  video_body_hand: 3.0
  video_hand: 1.0
  text_body: 1.0
