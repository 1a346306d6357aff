// SPDX-License-Identifier: BSD-3-Clause
// wbwam::nn umbrella: the neural-network modules (forward + backward), the parameter registry and
// the optimiser. Checkpoints (safetensors) are in wbwam/io/safetensors.hpp (needs wbwam::json).
#pragma once

#include "wbwam/nn/activations.hpp"
#include "wbwam/nn/attention.hpp"
#include "wbwam/nn/dit_block.hpp"
#include "wbwam/nn/feed_forward.hpp"
#include "wbwam/nn/linear.hpp"
#include "wbwam/nn/lr_schedule.hpp"
#include "wbwam/nn/modulation.hpp"
#include "wbwam/nn/module.hpp"
#include "wbwam/nn/norm.hpp"
#include "wbwam/nn/optim.hpp"
#include "wbwam/nn/output_head.hpp"
#include "wbwam/nn/parameters.hpp"
#include "wbwam/nn/rope.hpp"
#include "wbwam/nn/tensor.hpp"
#include "wbwam/nn/time_embedding.hpp"
