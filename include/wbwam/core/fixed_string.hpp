// SPDX-License-Identifier: BSD-3-Clause
// A string usable as a non-type template parameter: block<"body", 29>.
#pragma once

#include <algorithm>
#include <cstddef>
#include <string_view>

namespace wbwam {

template <std::size_t N>
struct fixed_string {
  char chars[N]{};  // includes the terminating '\0'

  constexpr fixed_string(const char (&s)[N]) { std::copy_n(s, N, chars); }  // NOLINT: implicit by design

  constexpr std::string_view view() const { return {chars, N - 1}; }
  static constexpr std::size_t size() { return N - 1; }

  template <std::size_t M>
  constexpr bool operator==(const fixed_string<M>& other) const {
    return view() == other.view();
  }
};

}  // namespace wbwam
