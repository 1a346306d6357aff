// SPDX-License-Identifier: BSD-3-Clause
// The message of the wbwam::error that `fn()` throws, for asserting that bad input is reported
// with what was expected and what came.
#pragma once

#include <string>

#include "wbwam/config.hpp"

namespace wbwam::test {

/// `fn()`'s wbwam::error message, or "<no wbwam::error thrown>" when it returns normally.
template <class Fn>
std::string error_of(Fn&& fn) {
  try {
    fn();
  } catch (const wbwam::error& e) {
    return e.what();
  }
  return "<no wbwam::error thrown>";
}

}  // namespace wbwam::test
