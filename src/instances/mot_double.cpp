// SPDX-License-Identifier: BSD-3-Clause
// The MoT and its inference engine for double (see instantiate.hpp); one scalar per file so that the
// two compile in parallel.
#include "wbwam/model/inference.hpp"
#include "wbwam/model/mot.hpp"

template class wbwam::model::mot<double>;
template class wbwam::model::inference_engine<double>;
