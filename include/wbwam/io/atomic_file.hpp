// SPDX-License-Identifier: BSD-3-Clause
// Writing a whole file so that a reader never sees a partial one: the bytes go to a temporary file
// in the same directory (`<path>.tmp.<pid>`), are flushed and closed, and the temporary is renamed
// over `path` (rename(2) replaces atomically within one file system). On any failure the temporary
// is removed, the old `path` (if any) is left untouched, and a wbwam::error names the file.
#pragma once

#include <cstdio>
#include <filesystem>
#include <string>
#include <string_view>
#include <system_error>

#include <unistd.h>

#include "wbwam/config.hpp"

namespace wbwam::io {

/// Replaces (or creates) `path` with `bytes`, atomically. Throws wbwam::error naming the file when
/// the directory does not exist, the temporary cannot be written in full (e.g. a full disk), or the
/// rename fails.
inline void write_file_atomically(const std::string& path, std::string_view bytes) {
  namespace fs = std::filesystem;
  WBWAM_CHECK(!path.empty(), "write_file_atomically: expected a file path, got an empty one");
  const fs::path target(path);
  std::error_code ec;
  WBWAM_CHECK(!fs::is_directory(target, ec), "write_file_atomically: '", path, "' is a directory, expected a file path");
  const fs::path parent = target.has_parent_path() ? target.parent_path() : fs::path(".");
  WBWAM_CHECK(fs::is_directory(parent, ec), "write_file_atomically: cannot write '", path, "': the directory '",
              parent.string(), "' does not exist");
  const std::string tmp = path + ".tmp." + std::to_string(::getpid());
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  WBWAM_CHECK(f != nullptr, "write_file_atomically: cannot create the temporary file '", tmp, "' for '", path, "'");
  const bool written = bytes.empty() || std::fwrite(bytes.data(), 1, bytes.size(), f) == bytes.size();
  const bool flushed = std::fflush(f) == 0;
  const bool closed = std::fclose(f) == 0;
  if (!(written && flushed && closed)) {
    fs::remove(tmp, ec);
    ::wbwam::detail::raise(::wbwam::detail::concat("write_file_atomically: writing '", path, "' failed (", bytes.size(),
                                 " bytes; disk full or I/O error); the previous file, if any, is unchanged"));
  }
  fs::rename(tmp, target, ec);
  if (ec) {
    std::error_code ignored;
    fs::remove(tmp, ignored);
    ::wbwam::detail::raise(::wbwam::detail::concat("write_file_atomically: renaming '", tmp, "' to '", path, "' failed: ", ec.message()));
  }
}

}  // namespace wbwam::io
