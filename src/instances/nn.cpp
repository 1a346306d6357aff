// SPDX-License-Identifier: BSD-3-Clause
// wbwam::nn's modules for float and double (see instantiate.hpp).
#include "instantiate.hpp"
#include "wbwam/nn.hpp"

namespace wbwam::nn {
WBWAM_INSTANTIATE_FLOAT_DOUBLE(gelu);
WBWAM_INSTANTIATE_FLOAT_DOUBLE(silu_module);
WBWAM_INSTANTIATE_FLOAT_DOUBLE(sdpa);
WBWAM_INSTANTIATE_FLOAT_DOUBLE(qkv_projection);
WBWAM_INSTANTIATE_FLOAT_DOUBLE(self_attention);
WBWAM_INSTANTIATE_FLOAT_DOUBLE(cross_attention);
WBWAM_INSTANTIATE_FLOAT_DOUBLE(dit_block);
WBWAM_INSTANTIATE_FLOAT_DOUBLE(feed_forward);
WBWAM_INSTANTIATE_FLOAT_DOUBLE(linear);
WBWAM_INSTANTIATE_FLOAT_DOUBLE(adaln_modulation);
WBWAM_INSTANTIATE_FLOAT_DOUBLE(layer_norm);
WBWAM_INSTANTIATE_FLOAT_DOUBLE(rms_norm);
WBWAM_INSTANTIATE_FLOAT_DOUBLE(adamw);
WBWAM_INSTANTIATE_FLOAT_DOUBLE(output_head);
WBWAM_INSTANTIATE_FLOAT_DOUBLE(parameter_registry);
WBWAM_INSTANTIATE_FLOAT_DOUBLE(time_embedder);
}  // namespace wbwam::nn
