// SPDX-License-Identifier: BSD-3-Clause
// The one way wbwam opens a file it reads (safetensors, stats JSON, motion CSV and clips.csv,
// URDF, the CLI's inputs) and writes (checkpoints, stats): see docs/architecture.md "Files".
//
// Reading: the path must name a regular file (after following symlinks) of at most `max_bytes`.
// A directory, a FIFO, a character or block device (/dev/zero), a socket, a missing or unreadable
// path, or a file larger than the limit is a wbwam::error naming the path and what it is, raised
// before a single byte is read: nothing blocks (the file is opened with O_NONBLOCK and checked with
// fstat on the opened descriptor, so a path swapped for a FIFO between the check and the open
// cannot hang the reader) and nothing allocates more than the file's size.
//
// Writing: the bytes go to `path + ".tmp.<pid>"` in the same folder, which is flushed and then
// renamed over `path`, so a reader never sees a half-written file.
#pragma once

#include <cerrno>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>
#include <string_view>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include "wbwam/config.hpp"

namespace wbwam::io {

/// Limits applied to every input file.
struct file_limits {
  std::uint64_t max_bytes = std::uint64_t(64) << 20;  ///< largest accepted file [bytes] (64 MiB)
};

/// What a stat mode is, in words ("a directory", "a FIFO (named pipe)", ...).
inline const char* file_kind_name(unsigned mode) {
  if (S_ISDIR(mode)) return "a directory";
  if (S_ISFIFO(mode)) return "a FIFO (named pipe)";
  if (S_ISCHR(mode)) return "a character device";
  if (S_ISBLK(mode)) return "a block device";
  if (S_ISSOCK(mode)) return "a socket";
  if (S_ISREG(mode)) return "a regular file";
  return "not a regular file";
}

/// Reads the whole of `path` after checking that it is a regular file of at most
/// `limits.max_bytes` bytes. `what` names the kind of input in the error ("stats file", ...).
inline std::string read_input_file(const std::string& path, std::string_view what, const file_limits& limits = {}) {
  WBWAM_CHECK(!path.empty(), what, ": expected a file path, got an empty string");
  const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC | O_NOCTTY);
  if (fd < 0) {
    const int e = errno;
    ::wbwam::detail::raise(::wbwam::detail::concat(what, ": cannot open '", path, "' (", std::strerror(e),
                                                   "; expected a readable regular file)"));
  }
  struct closer {
    int fd;
    ~closer() { ::close(fd); }
  } guard{fd};
  struct stat st {};
  WBWAM_CHECK(::fstat(fd, &st) == 0, what, " '", path, "': expected a regular file, cannot stat it (",
              std::strerror(errno), ")");
  WBWAM_CHECK(S_ISREG(st.st_mode), what, " '", path, "': expected a regular file, got ",
              file_kind_name(static_cast<unsigned>(st.st_mode)));
  const auto size = static_cast<std::uint64_t>(st.st_size);
  WBWAM_CHECK(size <= limits.max_bytes, what, " '", path, "': expected at most ", limits.max_bytes, " bytes, got ",
              size);
  std::string out(static_cast<std::size_t>(size), '\0');
  std::size_t got = 0;
  while (got < out.size()) {
    const ::ssize_t r = ::read(fd, out.data() + got, out.size() - got);
    if (r < 0 && errno == EINTR) continue;
    WBWAM_CHECK(r >= 0, what, " '", path, "': error while reading (", std::strerror(errno), ")");
    if (r == 0) break;
    got += static_cast<std::size_t>(r);
  }
  WBWAM_CHECK(got == out.size(), what, " '", path, "': expected ", out.size(), " bytes, read ", got,
              " (the file shrank while it was read)");
  char extra = 0;
  ::ssize_t r = 0;
  do r = ::read(fd, &extra, 1);
  while (r < 0 && errno == EINTR);
  WBWAM_CHECK(r == 0, what, " '", path, "': the file grew while it was read (expected ", out.size(), " bytes)");
  return out;
}

/// Writes `bytes` to `path` through a temporary file in the same folder (flushed and fsync'ed) and a
/// rename, so a reader never sees a partial file. On any failure the temporary is removed, the old
/// `path` (if any) is left untouched, and a wbwam::error names the file (prefixed by `what`): a path
/// that is a directory, a folder that does not exist, a short write (disk full), a failed rename.
inline void write_file_atomically(const std::string& path,
                                  std::string_view bytes,
                                  std::string_view what = "write_file_atomically") {
  WBWAM_CHECK(!path.empty(), what, ": expected a file path to write, got an empty string");
  {
    namespace fs = std::filesystem;
    std::error_code ec;
    const fs::path target(path);
    WBWAM_CHECK(!fs::is_directory(target, ec), what, " '", path, "' is a directory, expected a file path");
    const fs::path parent = target.has_parent_path() ? target.parent_path() : fs::path(".");
    WBWAM_CHECK(fs::is_directory(parent, ec), what, ": cannot write '", path, "': the directory '", parent.string(),
                "' does not exist");
  }
  const std::string tmp = path + ".tmp." + std::to_string(static_cast<long>(::getpid()));
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  if (f == nullptr) {
    const int e = errno;
    ::wbwam::detail::raise(::wbwam::detail::concat(what, " '", path, "': cannot create '", tmp, "' for writing (", std::strerror(e),
                                 ")"));
  }
  const bool written = std::fwrite(bytes.data(), 1, bytes.size(), f) == bytes.size();
  const bool flushed = std::fflush(f) == 0 && ::fsync(::fileno(f)) == 0;
  const bool closed = std::fclose(f) == 0;
  if (!(written && flushed && closed)) {
    const int e = errno;
    std::remove(tmp.c_str());
    ::wbwam::detail::raise(::wbwam::detail::concat(what, " '", path, "': failed to write ", bytes.size(), " bytes (", std::strerror(e),
                                 ")"));
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const int e = errno;
    std::remove(tmp.c_str());
    ::wbwam::detail::raise(::wbwam::detail::concat(what, " '", path, "': cannot rename the temporary file into place (",
                                 std::strerror(e), ")"));
  }
}

}  // namespace wbwam::io
