// SPDX-License-Identifier: BSD-3-Clause
// wbwam: version, the error type, and the three error tiers (static_assert / WBWAM_ASSERT / WBWAM_CHECK).
#pragma once

#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>

#define WBWAM_VERSION_MAJOR 0
#define WBWAM_VERSION_MINOR 1
#define WBWAM_VERSION_PATCH 0

namespace wbwam {

/// The one exception type wbwam throws for bad input: wrong shapes, NaN/inf, malformed files,
/// unknown names. Its message always says what was expected and what came.
class error : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

namespace detail {

template <class... Args>
std::string concat(Args&&... args) {
  std::ostringstream os;
  os.precision(17);
  (os << ... << std::forward<Args>(args));
  return os.str();
}

/// Cold, out-of-line throw so that checks in hot code stay a compare and a branch.
[[noreturn, gnu::cold, gnu::noinline]] inline void raise(const std::string& message) {
  throw ::wbwam::error("wbwam: " + message);
}

}  // namespace detail
}  // namespace wbwam

/// Always-on check at a public boundary. The message parts are streamed together, e.g.
/// `WBWAM_CHECK(x.rows() == 32, "chunk rows: expected 32, got ", x.rows())`.
#define WBWAM_CHECK(cond, ...)                                                 \
  do {                                                                         \
    if (!(cond)) [[unlikely]]                                                  \
      ::wbwam::detail::raise(::wbwam::detail::concat(__VA_ARGS__));            \
  } while (false)

/// `WBWAM_CHECK_SIZE(actual, expected, "what")` -> "what: expected E, got A".
#define WBWAM_CHECK_SIZE(actual, expected, what)                                          \
  do {                                                                                    \
    if (!((actual) == (expected))) [[unlikely]]                                           \
      ::wbwam::detail::raise(::wbwam::detail::concat(what, ": expected ", (expected),     \
                                                     ", got ", (actual)));                \
  } while (false)

/// Internal invariant; compiled (so it keeps type-checking) but evaluated only in debug builds.
#ifdef NDEBUG
#define WBWAM_ASSERT(cond) ((void)sizeof(!(cond)))
#else
#include <cassert>
#define WBWAM_ASSERT(cond) assert(cond)
#endif

/// Explicit-instantiation declarations of the big class templates for float and double, written
/// once at the end of each heavy header (nn modules, the MoT, the inference engine). Off by default:
/// wbwam stays header-only. A project that defines WBWAM_EXTERN_TEMPLATES (and links the
/// instantiation library wbwam::instances, which defines it for its users) compiles each of them
/// once instead of in every translation unit (docs/build.md).
#ifdef WBWAM_EXTERN_TEMPLATES
#define WBWAM_EXTERN_TEMPLATE_FLOAT_DOUBLE(...)     \
  extern template class __VA_ARGS__<float>;        \
  extern template class __VA_ARGS__<double>
#else
#define WBWAM_EXTERN_TEMPLATE_FLOAT_DOUBLE(...) static_assert(true)
#endif

/// The same for the trainer's class templates at float (train::trainer and train::policy), which
/// need yaml-cpp and nlohmann-json: WBWAM_EXTERN_TRAIN_TEMPLATES, defined
/// for its users by the instantiation library wbwam::train_instances (docs/build.md).
#ifdef WBWAM_EXTERN_TRAIN_TEMPLATES
#define WBWAM_EXTERN_TEMPLATE_FLOAT(...) extern template class __VA_ARGS__<float>
#else
#define WBWAM_EXTERN_TEMPLATE_FLOAT(...) static_assert(true)
#endif

