// SPDX-License-Identifier: BSD-3-Clause
// Rendered egocentric head-camera frames of the G1 (docs/render.md).
#pragma once

#include "wbwam/render/camera.hpp"
#include "wbwam/render/rasterizer.hpp"
#include "wbwam/render/scene.hpp"
#include "wbwam/render/window.hpp"
