// SPDX-License-Identifier: BSD-3-Clause
// Learning-rate schedules: linear warm-up then cosine decay to a floor, in the HuggingFace shape
// (warm-up from 0) or the WB-WAM reference trainer's (warm-up from lr/W, PyTorch LinearLR +
// CosineAnnealingLR in a SequentialLR; `training/src/wbwam/trainer.py`, `_build_scheduler`).
#pragma once

#include <algorithm>
#include <cmath>
#include <numbers>

#include "wbwam/config.hpp"

namespace wbwam::nn {

/// Linear warm-up then cosine decay. For optimiser step k (0-based: the number of optimiser steps
/// already taken, i.e. the lr the (k+1)-th update uses), with s = warmup_start_factor:
///   k < W:  lr = peak · (s + (1 − s)·k / W)
///   k ≥ W:  lr = min + ½(peak − min)(1 + cos(π·p)),  p = min(1, (k − W)/(K − W))
/// so lr(W) = peak and lr(k ≥ K) = min. Requires 0 ≤ W ≤ K (W = K: peak after warm-up) and s in [0, 1].
///  - s = 0 is HuggingFace's `get_cosine_schedule_with_warmup` (with a floor): lr(0) = 0.
///  - s = 1/W is the WB-WAM reference (`LinearLR(start_factor=1/W, end_factor=1, total_iters=W)`,
///    then `CosineAnnealingLR(T_max=K−W, eta_min=min)` from step W): lr(0) = peak/W; use
///    `reference_warmup_cosine(peak, total)`.
struct warmup_cosine_schedule {
  double peak_lr = 1e-4;
  double min_lr = 0.0;
  long warmup_steps = 0;
  long total_steps = 1;
  double warmup_start_factor = 0.0;

  double operator()(long step) const {
    WBWAM_CHECK(step >= 0, "warmup_cosine_schedule: expected a step >= 0, got ", step);
    WBWAM_CHECK(warmup_steps >= 0 && total_steps >= warmup_steps && peak_lr >= min_lr && min_lr >= 0,
                "warmup_cosine_schedule: expected 0 <= warmup <= total and 0 <= min_lr <= peak_lr, got warmup ",
                warmup_steps, ", total ", total_steps, ", min_lr ", min_lr, ", peak_lr ", peak_lr);
    WBWAM_CHECK(warmup_start_factor >= 0 && warmup_start_factor <= 1,
                "warmup_cosine_schedule: expected warmup_start_factor in [0, 1], got ", warmup_start_factor);
    if (step < warmup_steps) {
      const double s = warmup_start_factor;
      return peak_lr * (s + (1.0 - s) * static_cast<double>(step) / static_cast<double>(warmup_steps));
    }
    if (total_steps == warmup_steps) return peak_lr;
    const double p =
        std::min(1.0, static_cast<double>(step - warmup_steps) / static_cast<double>(total_steps - warmup_steps));
    return min_lr + 0.5 * (peak_lr - min_lr) * (1.0 + std::cos(std::numbers::pi * p));
  }
};

/// The reference trainer's warm-up length for `total_steps` optimiser steps:
/// W = min(⌊0.05·K⌋, K − 1) (`warmup_steps = int(total_train_steps * 0.05)`, clamped by
/// `_build_scheduler` to [0, K − 1]).
inline long reference_warmup_steps(long total_steps) {
  WBWAM_CHECK(total_steps >= 1, "reference_warmup_steps: expected total_steps >= 1, got ", total_steps);
  const auto w = static_cast<long>(static_cast<double>(total_steps) * 0.05);
  return std::clamp(w, 0L, total_steps - 1);
}

/// The WB-WAM reference schedule for K = total_steps optimiser steps at peak learning rate `lr`:
/// W = reference_warmup_steps(K); lr(k) = lr·(1/W + (1 − 1/W)·k/W) for k < W (from lr/W, not 0),
/// then cosine from lr at k = W down to the floor 0.01·lr at k = K. Without a warm-up (K < 20,
/// W = 0) the cosine starts at k = 0.
inline warmup_cosine_schedule reference_warmup_cosine(double lr, long total_steps) {
  WBWAM_CHECK(std::isfinite(lr) && lr > 0, "reference_warmup_cosine: expected lr > 0, got ", lr);
  const long w = reference_warmup_steps(total_steps);
  return warmup_cosine_schedule{lr, 0.01 * lr, w, total_steps, w > 0 ? 1.0 / static_cast<double>(w) : 0.0};
}

}  // namespace wbwam::nn
