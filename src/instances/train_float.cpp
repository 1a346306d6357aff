// SPDX-License-Identifier: BSD-3-Clause
// The trainer and the trained policy for float (WBWAM_EXTERN_TEMPLATE_FLOAT, config.hpp): the library
// wbwam::train_instances holds their code, with that of the training step and the FK term they
// instantiate, once. They need yaml-cpp and nlohmann-json, so they are a library of their own.
#include "wbwam/train/policy.hpp"
#include "wbwam/train/trainer.hpp"

template class wbwam::train::trainer<float>;
template class wbwam::train::policy<float>;
