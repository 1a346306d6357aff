// SPDX-License-Identifier: BSD-3-Clause
// Umbrella: the MaskStrategy concept, the reference / masked-mean / none strategies, mask builders
// from source annotations, and the video loss.
#pragma once

#include "wbwam/masking/concepts.hpp"
#include "wbwam/masking/mask_builder.hpp"
#include "wbwam/masking/strategies.hpp"
#include "wbwam/masking/video_loss.hpp"
