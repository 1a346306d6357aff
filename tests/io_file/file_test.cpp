// SPDX-License-Identifier: BSD-3-Clause
// io/file.hpp: read_input_file opens only regular files of bounded size, and every loader that reads
// a file (safetensors, stats JSON, motion CSV, clips.csv, URDF) goes through it: a directory, a FIFO
// (no writer: a blocking open would hang forever) and /dev/zero (endless) are refused at once with the
// path and what it is.
#include "wbwam/io/file.hpp"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>

#include "error_of.hpp"
#include "wbwam/io/motion_csv.hpp"
#include "wbwam/io/safetensors.hpp"
#include "wbwam/io/stats_json.hpp"
#if defined(WBWAM_HAS_URDF)
#include "wbwam/io/urdf.hpp"
#endif

namespace {

namespace fs = std::filesystem;
using wbwam::test::error_of;

struct special_files {
  fs::path dir, fifo, file;
  special_files() {
    dir = fs::path(::testing::TempDir()) / ("wbwam_io_file_" + std::to_string(::getpid()));
    fs::create_directories(dir / "sub");
    fifo = dir / "fifo";
    EXPECT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
    file = dir / "ok.txt";
    std::ofstream(file) << "hello";
  }
  ~special_files() {
    std::error_code ec;
    fs::remove_all(dir, ec);
  }
};

bool contains(const std::string& s, const std::string& needle) { return s.find(needle) != std::string::npos; }

// Runs `load` on each special path: each must fail within a second with a message naming the path
// and what it is.
void expect_refused(const std::function<void(const std::string&)>& load, const special_files& f) {
  const struct {
    std::string path, kind;
  } cases[] = {{(f.dir / "sub").string(), "got a directory"},
               {f.fifo.string(), "got a FIFO (named pipe)"},
               {"/dev/zero", "got a character device"},
               {(f.dir / "missing").string(), "cannot open"}};
  for (const auto& c : cases) {
    const auto t0 = std::chrono::steady_clock::now();
    const std::string e = error_of([&] { load(c.path); });
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    EXPECT_TRUE(contains(e, "'" + c.path + "'")) << e;
    EXPECT_TRUE(contains(e, c.kind)) << e;
    EXPECT_LT(s, 1.0) << c.path;
  }
}

}  // namespace

TEST(InputFile, ReadsARegularFileAndRefusesEverythingElse) {
  const special_files f;
  EXPECT_EQ(wbwam::io::read_input_file(f.file.string(), "test"), "hello");
  expect_refused([](const std::string& p) { (void)wbwam::io::read_input_file(p, "test"); }, f);
  const std::string e = error_of([&] { (void)wbwam::io::read_input_file(f.file.string(), "test", {4}); });
  EXPECT_TRUE(contains(e, "expected at most 4 bytes, got 5")) << e;
  EXPECT_TRUE(contains(error_of([] { (void)wbwam::io::read_input_file("", "test"); }), "expected a file path"));
}

TEST(InputFile, AtomicWriteReplacesTheFileAndLeavesNoTemporary) {
  const special_files f;
  const std::string p = (f.dir / "out.bin").string();
  wbwam::io::write_file_atomically(p, "first", "test");
  wbwam::io::write_file_atomically(p, "second", "test");
  EXPECT_EQ(wbwam::io::read_input_file(p, "test"), "second");
  std::size_t n = 0;
  for (const auto& e : fs::directory_iterator(f.dir)) n += e.path().filename().string().rfind("out.bin", 0) == 0;
  EXPECT_EQ(n, 1u);
  const std::string e = error_of([&] { wbwam::io::write_file_atomically((f.dir / "nodir" / "x").string(), "x", "test"); });
  EXPECT_TRUE(contains(e, "the directory")) << e;
  EXPECT_TRUE(contains(e, "does not exist")) << e;
}

TEST(InputFile, EveryLoaderRefusesDirectoriesFifosAndDevices) {
  const special_files f;
  expect_refused([](const std::string& p) { (void)wbwam::io::safetensors_file::read(p); }, f);
  expect_refused([](const std::string& p) { (void)wbwam::load_stats_json(p); }, f);
  expect_refused([](const std::string& p) { (void)wbwam::io::load_motion_csv(p); }, f);
  expect_refused([](const std::string& p) { (void)wbwam::io::load_motion_index(p); }, f);
#if defined(WBWAM_HAS_URDF)
  expect_refused([](const std::string& p) { (void)wbwam::load_urdf_file(p); }, f);
#endif
}

TEST(InputFile, SafetensorsErrorsNameThePath) {
  const special_files f;
  const std::string p = (f.dir / "bad.safetensors").string();
  std::ofstream(p, std::ios::binary) << "abc";
  const std::string e = error_of([&] { (void)wbwam::io::safetensors_file::read(p); });
  EXPECT_TRUE(contains(e, "safetensors file '" + p + "': safetensors: truncated file")) << e;
}
