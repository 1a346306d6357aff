// SPDX-License-Identifier: BSD-3-Clause
// The explicit-instantiation definitions behind WBWAM_EXTERN_TEMPLATE_FLOAT_DOUBLE (config.hpp):
// each .cpp of this folder includes the headers of one group and instantiates every listed class
// template for float and double, so the library wbwam::instances holds their code once.
#pragma once

#define WBWAM_INSTANTIATE_FLOAT_DOUBLE(...) \
  template class __VA_ARGS__<float>;        \
  template class __VA_ARGS__<double>
