// SPDX-License-Identifier: BSD-3-Clause
// A fresh scratch folder per test (removed at the end), and tiny hand-made episodes.
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <string>

#include "wbwam/data/episode.hpp"

namespace wbwam_test {

struct scratch_dir {
  std::filesystem::path path;
  scratch_dir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    path = std::filesystem::temp_directory_path() /
           ("wbwam_data_" + std::to_string(::getpid()) + "_" + info->test_suite_name() + "_" + info->name());
    std::filesystem::remove_all(path);
    std::filesystem::create_directories(path);
  }
  ~scratch_dir() {
    std::error_code ec;
    std::filesystem::remove_all(path, ec);
  }
  std::string operator/(const std::string& s) const { return (path / s).string(); }
};

/// An episode of n rows with rows(i, d) = tag + i + d / 128 (exact in float), body + root valid,
/// the hands valid on even rows only.
inline wbwam::data::episode tiny_episode(const std::string& name, wbwam::index_t n, float tag = 0,
                                         const std::string& source = "text_body", const std::string& text = "wave") {
  using wbwam::data::row_dim;
  wbwam::data::episode e;
  e.name = name;
  e.source = source;
  e.text = text;
  e.fps = 20;
  e.rows.resize(n, row_dim);
  e.mask.setZero(n, row_dim);
  for (wbwam::index_t i = 0; i < n; ++i)
    for (wbwam::index_t d = 0; d < row_dim; ++d) {
      e.rows(i, d) = d < 72 ? tag + float(i) + float(d) / 128.0f : 0.0f;
      e.mask(i, d) = d < 32 ? 1 : (d < 72 && i % 2 == 0 ? 1 : 0);
    }
  return e;
}

}  // namespace wbwam_test
