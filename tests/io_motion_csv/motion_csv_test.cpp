// SPDX-License-Identifier: BSD-3-Clause
// io/motion_csv.hpp: golden values of shipped clips, the clip index, resampling, and every
// malformed-input error (small bad files written to a temporary folder).
#include "wbwam/io/motion_csv.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "error_of.hpp"

namespace {

using wbwam::io::motion_clip;
using wbwam::test::error_of;
namespace fs = std::filesystem;

const std::string data_dir = std::string(WBWAM_DATA_DIR) + "/g1_motions";

std::string header() {
  std::string h;
  for (std::size_t c = 0; c < wbwam::io::motion_csv_columns.size(); ++c) {
    if (c) h += ',';
    h += wbwam::io::motion_csv_columns[c];
  }
  return h;
}

/// A valid row at time t: joint k = 0.01·k + t, root = (0.1, 0.2, 0.3), position = (t, 0, 0.8).
std::string row(double t, int columns = 36) {
  std::string r;
  char buf[64];
  for (int c = 0; c < columns; ++c) {
    double v = 0;
    if (c == 0)
      v = t;
    else if (c <= 29)
      v = 0.01 * (c - 1) + t;
    else if (c <= 32)
      v = 0.1 * (c - 29);
    else
      v = c == 33 ? t : (c == 34 ? 0.0 : 0.8);
    std::snprintf(buf, sizeof buf, "%.6f", v);
    if (c) r += ',';
    r += buf;
  }
  return r;
}

std::string valid_text(int frames = 4, double fps = 30) {
  std::string s = header() + "\n";
  for (int f = 0; f < frames; ++f) s += row(f / fps) + "\n";
  return s;
}

class temp_dir {
 public:
  temp_dir()
      : path_(fs::temp_directory_path() /
              ("wbwam_motion_csv_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) + "_" +
               std::to_string(reinterpret_cast<std::uintptr_t>(this)))) {
    fs::create_directories(path_);
  }
  ~temp_dir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  std::string write(const std::string& name, const std::string& text) const {
    const std::string p = (path_ / name).string();
    std::ofstream(p, std::ios::binary) << text;
    return p;
  }
  std::string path() const { return path_.string(); }

 private:
  fs::path path_;
};

std::string load_error(const std::string& text, const wbwam::io::motion_csv_options& opt = {}) {
  const temp_dir dir;
  const std::string p = dir.write("bad.csv", text);
  return error_of([&] { (void)wbwam::io::load_motion_csv(p, opt); });
}

TEST(MotionCsv, GoldenAsapWalk) {
  const motion_clip c = wbwam::io::load_motion_csv(data_dir + "/asap_walk_level1.csv");
  EXPECT_EQ(c.frames(), 152);  // clips.csv: frames 152
  EXPECT_NEAR(c.fps, 30.0, 1e-4);
  EXPECT_EQ(c.joints.cols(), 29);
  // First row: t 0, left_hip_pitch -0.338720, left_elbow (SDK 18) 1.043634, wrists exactly 0 (ASAP).
  EXPECT_DOUBLE_EQ(c.joints(0, 0), -0.338720);
  EXPECT_DOUBLE_EQ(c.joints(0, 1), 0.347673);
  EXPECT_DOUBLE_EQ(c.joints(0, 18), 1.043634);
  for (int k : {19, 20, 21, 26, 27, 28}) EXPECT_EQ(c.joints(0, k), 0.0);
  EXPECT_DOUBLE_EQ(c.joints(0, 28), 0.0);
  EXPECT_DOUBLE_EQ(c.root(0, 0), -0.052216);
  EXPECT_DOUBLE_EQ(c.root(0, 1), 0.211169);
  EXPECT_DOUBLE_EQ(c.root(0, 2), -0.162430);
  EXPECT_DOUBLE_EQ(c.position(0, 0), 0.0);
  EXPECT_DOUBLE_EQ(c.position(0, 2), 0.811110);
  // Last row: t 5.033333.
  EXPECT_DOUBLE_EQ(c.joints(151, 0), -0.119969);
  EXPECT_DOUBLE_EQ(c.joints(151, 25), 0.979577);
  EXPECT_DOUBLE_EQ(c.root(151, 2), -0.475273);
  EXPECT_DOUBLE_EQ(c.position(151, 0), 1.761921);
  EXPECT_DOUBLE_EQ(c.position(151, 1), -0.126757);
  EXPECT_DOUBLE_EQ(c.position(151, 2), 0.851239);
  EXPECT_NEAR(c.duration(), 5.033333, 1e-9);  // from the stored times (6 decimals), so fps ≈ 30.000002
}

TEST(MotionCsv, GoldenG1MovesHandsUpThroughTheIndex) {
  const auto index = wbwam::io::load_motion_index(data_dir + "/clips.csv");
  const auto it =
      std::find_if(index.begin(), index.end(), [](const auto& e) { return e.file == "g1moves_B_HandsUp.csv"; });
  ASSERT_NE(it, index.end());
  EXPECT_EQ(it->frames, 442);
  EXPECT_EQ(it->fps, 60.0);
  EXPECT_EQ(it->label, "hands up (raise both arms)");
  EXPECT_EQ(it->motion_type, "arms");
  const motion_clip c = wbwam::io::load_motion_clip(data_dir, *it);
  EXPECT_EQ(c.frames(), 442);
  EXPECT_EQ(c.fps, 60.0);
  EXPECT_DOUBLE_EQ(c.joints(0, 0), 0.091409);
  EXPECT_DOUBLE_EQ(c.joints(0, 28), 0.005106);
  EXPECT_DOUBLE_EQ(c.root(0, 0), -0.087671);
  EXPECT_DOUBLE_EQ(c.joints(441, 18), 1.390753);
  EXPECT_DOUBLE_EQ(c.root(441, 2), 0.015262);
  EXPECT_DOUBLE_EQ(c.position(441, 2), 0.816267);
}

TEST(MotionIndex, EveryShippedClipLoadsWithItsFrameCount) {
  const auto index = wbwam::io::load_motion_index(data_dir + "/clips.csv");
  ASSERT_EQ(index.size(), 27u);
  // A quoted label with a comma-free doubled quote (CSV escaping).
  const auto cr7 =
      std::find_if(index.begin(), index.end(), [](const auto& e) { return e.file == "asap_cr7_siuuu_level1.csv"; });
  ASSERT_NE(cr7, index.end());
  EXPECT_EQ(cr7->label, "Cristiano Ronaldo \"Siuuu\" celebration (jump and turn)");
  for (const auto& e : index) {
    const motion_clip c = wbwam::io::load_motion_clip(data_dir, e);
    EXPECT_EQ(c.frames(), e.frames) << e.file;
    EXPECT_TRUE(c.joints.allFinite()) << e.file;
  }
}

TEST(MotionIndex, QuotedFieldsAndErrors) {
  const std::string h = "file,fps,frames,motion_type,label\r\n";
  const auto idx =
      wbwam::io::parse_motion_index(h + "a.csv,30,10,arms,\"wave, then \"\"bow\"\"\"\r\nb.csv,60,5,x,y\r\n", "idx");
  ASSERT_EQ(idx.size(), 2u);
  EXPECT_EQ(idx[0].label, "wave, then \"bow\"");
  EXPECT_EQ(idx[1].fps, 60.0);
  EXPECT_EQ(idx[1].frames, 5);
  auto err = [&](const std::string& body) {
    return error_of([&] { (void)wbwam::io::parse_motion_index(body, "idx"); });
  };
  EXPECT_NE(err("file,fps,frames,label\na,1,2,x\n").find("expected one column 'motion_type', got 0"),
            std::string::npos);
  EXPECT_NE(err(h + "a.csv,30,10,arms\n").find("idx: line 2: expected 5 columns (as the header), got 4"),
            std::string::npos);
  EXPECT_NE(
      err(h + "a.csv,thirty,10,arms,x\n").find("line 2, column 'fps': expected a finite number > 0, got 'thirty'"),
      std::string::npos);
  EXPECT_NE(err(h + "a.csv,30,1.5,arms,x\n").find("column 'frames': expected an integer >= 2, got '1.5'"),
            std::string::npos);
  EXPECT_NE(err(h + "a.csv,30,10,arms,\n").find("column 'label': expected a text label"), std::string::npos);
  EXPECT_NE(err(h + "a.csv,30,10,arms,x\na.csv,30,10,arms,y\n").find("line 3, column 'file': expected unique names"),
            std::string::npos);
  EXPECT_NE(err(h + "a.csv,30,10,arms,\"open\n").find("expected a closing quote"), std::string::npos);
  EXPECT_EQ(wbwam::io::parse_motion_index(h + "a.csv,30,10,arms,say \"hi\"\n", "idx")[0].label, "say \"hi\"");
  EXPECT_NE(err(h + "a.csv,30,10,arms,\"x\"y\n").find("expected ',' or a line break after a closing quote"),
            std::string::npos);
  EXPECT_NE(err(h).find("expected at least one clip row"), std::string::npos);
  EXPECT_NE(err("").find("expected a header line"), std::string::npos);
}

TEST(MotionCsv, ValidSyntheticFileAndCrLf) {
  const motion_clip c = wbwam::io::parse_motion_csv(valid_text(4, 30), "mem");
  EXPECT_EQ(c.frames(), 4);
  EXPECT_NEAR(c.fps, 30.0, 1e-3);
  EXPECT_NEAR(c.joints(2, 5), 0.116667, 1e-12);
  std::string crlf = valid_text(3, 60);
  for (std::size_t p = crlf.find('\n'); p != std::string::npos; p = crlf.find('\n', p + 2)) crlf.insert(p, 1, '\r');
  EXPECT_EQ(wbwam::io::parse_motion_csv(crlf, "crlf").frames(), 3);
}

TEST(MotionCsvErrors, MissingFile) {
  EXPECT_NE(error_of([] {
              (void)wbwam::io::load_motion_csv("/nonexistent/clip.csv");
            }).find("cannot open '/nonexistent/clip.csv'"),
            std::string::npos);
}

TEST(MotionCsvErrors, Header) {
  EXPECT_NE(load_error("").find("expected a header line, got an empty file"), std::string::npos);
  std::string h = header();
  const std::string wrong_name = h.replace(h.find("left_knee"), 9, "left_kne") + "\n" + row(0) + "\n" + row(0.1) + "\n";
  const std::string e = load_error(wrong_name);
  EXPECT_NE(e.find("bad.csv: line 1 (header), column 5: expected 'left_knee', got 'left_kne'"), std::string::npos) << e;
  const std::string short_header = header().substr(0, header().rfind(',')) + "\n" + row(0) + "\n";
  EXPECT_NE(load_error(short_header).find("line 1 (header): expected 36 columns, got 35"), std::string::npos);
}

TEST(MotionCsvErrors, ColumnCountAndBlankLines) {
  std::string s = header() + "\n" + row(0) + "\n" + row(1.0 / 30, 35) + "\n";
  EXPECT_NE(load_error(s).find("bad.csv: line 3: expected 36 columns, got 35"), std::string::npos);
  s = header() + "\n" + row(0) + "\n" + row(1.0 / 30) + ",0.5\n";
  EXPECT_NE(load_error(s).find("line 3: expected 36 columns, got 37"), std::string::npos);
  s = header() + "\n" + row(0) + "\n\n" + row(1.0 / 30) + "\n";
  EXPECT_NE(load_error(s).find("line 3: expected 36 columns, got 1 (a blank line)"), std::string::npos);
  s = header() + "\n" + row(0) + "\n";
  EXPECT_NE(load_error(s).find("expected at least 2 frames (a time step), got 1"), std::string::npos);
}

TEST(MotionCsvErrors, NonNumbersAndNonFinite) {
  auto with_field = [](int column, const std::string& v) {
    std::string r = row(1.0 / 30);
    std::size_t start = 0;
    for (int c = 0; c < column; ++c) start = r.find(',', start) + 1;
    const std::size_t end = r.find(',', start);
    r.replace(start, end == std::string::npos ? std::string::npos : end - start, v);
    return header() + "\n" + row(0) + "\n" + r + "\n" + row(2.0 / 30) + "\n";
  };
  EXPECT_NE(load_error(with_field(4, "abc")).find("line 3, column 5 'left_knee': expected a finite number, got 'abc'"),
            std::string::npos);
  EXPECT_NE(load_error(with_field(30, "nan")).find("column 31 'root_roll': expected a finite number, got 'nan'"),
            std::string::npos);
  EXPECT_NE(load_error(with_field(35, "inf")).find("column 36 'root_z': expected a finite number, got 'inf'"),
            std::string::npos);
  EXPECT_NE(load_error(with_field(2, "1e999")).find("column 3 'left_hip_roll': expected a finite number"),
            std::string::npos);
  EXPECT_NE(load_error(with_field(1, "")).find("column 2 'left_hip_pitch': expected a finite number, got ''"),
            std::string::npos);
  EXPECT_NE(load_error(with_field(1, " 0.1")).find("got ' 0.1'"), std::string::npos);
  EXPECT_NE(load_error(with_field(1, "0.1x")).find("got '0.1x'"), std::string::npos);
  EXPECT_NE(load_error(with_field(1, "+0.1")).find("got '+0.1'"), std::string::npos);
}

TEST(MotionCsvErrors, TimeColumn) {
  auto rows = [](std::initializer_list<double> ts) {
    std::string s = header() + "\n";
    for (double t : ts) s += row(t) + "\n";
    return s;
  };
  EXPECT_NE(load_error(rows({0.1, 0.2, 0.3})).find("line 2, column 1 't': expected the first time 0, got 0.1"),
            std::string::npos);
  EXPECT_NE(load_error(rows({0, 0.1, 0.1, 0.3})).find("line 4, column 1 't': expected a time after 0.1, got 0.1"),
            std::string::npos);
  EXPECT_NE(load_error(rows({0, 0.1, 0.0, 0.3})).find("line 4, column 1 't': expected a time after 0.1, got 0"),
            std::string::npos);
  const std::string e = load_error(rows({0, 0.1, 0.25, 0.3}));
  EXPECT_NE(e.find("line 4, column 1 't': expected a uniform step of 0.1"), std::string::npos) << e;
  EXPECT_NE(e.find("(from 0.1 to 0.25)"), std::string::npos) << e;
  wbwam::io::motion_csv_options opt;
  opt.expected_fps = 60.0;
  EXPECT_NE(load_error(valid_text(4, 30), opt).find("expected 60 fps"), std::string::npos);
  opt.expected_fps.reset();
  opt.expected_frames = 5;
  EXPECT_NE(load_error(valid_text(4, 30), opt).find("expected 5 frames, got 4"), std::string::npos);
  opt.expected_frames.reset();
  opt.time_tolerance = 0;
  EXPECT_NE(load_error(valid_text(4, 30), opt).find("time_tolerance: expected a finite value > 0"), std::string::npos);
}

TEST(MotionCsv, LoadClipChecksTheIndexEntry) {
  const temp_dir dir;
  dir.write("c.csv", valid_text(4, 30));
  wbwam::io::motion_clip_entry e{"c.csv", 30, 5, "x", "y"};
  EXPECT_NE(error_of([&] { (void)wbwam::io::load_motion_clip(dir.path(), e); }).find("expected 5 frames, got 4"),
            std::string::npos);
  e.frames = 4;
  EXPECT_EQ(wbwam::io::load_motion_clip(dir.path(), e).frames(), 4);
}

TEST(MotionCsv, ResampleLinear) {
  motion_clip c;
  c.fps = 30;
  c.joints.resize(4, 29);
  c.root.resize(4, 3);
  c.position.resize(4, 3);
  for (int f = 0; f < 4; ++f) {
    c.joints.row(f).setConstant(double(f));
    c.root.row(f).setConstant(10.0 * f);
    c.position.row(f).setConstant(-1.0 * f);
  }
  // 0.1 s of clip at 20 Hz: t = 0, 0.05, 0.1 → source frames 0, 1.5, 3.
  const motion_clip r = wbwam::io::resample_linear(c, 20);
  ASSERT_EQ(r.frames(), 3);
  EXPECT_EQ(r.fps, 20.0);
  EXPECT_DOUBLE_EQ(r.joints(0, 7), 0.0);
  EXPECT_DOUBLE_EQ(r.joints(1, 7), 1.5);
  EXPECT_DOUBLE_EQ(r.joints(2, 28), 3.0);
  EXPECT_DOUBLE_EQ(r.root(1, 2), 15.0);
  EXPECT_DOUBLE_EQ(r.position(1, 0), -1.5);
  // Same rate: identical frames.
  const motion_clip same = wbwam::io::resample_linear(c, 30);
  ASSERT_EQ(same.frames(), 4);
  EXPECT_EQ(same.joints, c.joints);
  // A shipped 60 Hz clip at 20 Hz: every third frame exactly.
  const motion_clip h = wbwam::io::load_motion_csv(data_dir + "/g1moves_B_HandsUp.csv");
  const motion_clip h20 = wbwam::io::resample_linear(h, 20);
  EXPECT_EQ(h20.frames(), 148);  // 441 / 3 + 1
  for (int k : {0, 1, 50, 147}) EXPECT_NEAR((h20.joints.row(k) - h.joints.row(3 * k)).cwiseAbs().maxCoeff(), 0.0, 1e-9);
  EXPECT_NE(error_of([&] { (void)wbwam::io::resample_linear(c, 0); }).find("expected a finite rate > 0"),
            std::string::npos);
}

}  // namespace

// --- Hardening (issue 17) ---------------------------------------------------------------------

TEST(MotionCsvHardening, ByteOrderMarkIsSkippedAndControlBytesAreShown) {
  const std::string bom = "\xEF\xBB\xBF";
  EXPECT_EQ(wbwam::io::parse_motion_csv(bom + valid_text(4, 30), "bom").frames(), 4);
  EXPECT_EQ(wbwam::io::parse_motion_index(bom + "file,fps,frames,motion_type,label\na.csv,30,4,x,y\n", "idx").size(), 1u);
  // Any other invisible byte is shown escaped, so the message does not read "expected 't', got 't'".
  const std::string e = load_error("\xC2\xA0" + valid_text(4, 30));
  EXPECT_NE(e.find("column 1: expected 't', got '\\xC2\\xA0t'"), std::string::npos) << e;
}

TEST(MotionCsvHardening, RepeatedOrMissingFramesAreBlamedOnTheirOwnLine) {
  auto rows = [](std::initializer_list<double> ts) {
    std::string s = header() + "\n";
    for (double t : ts) s += row(t) + "\n";
    return s;
  };
  // A repeated frame late in the clip: the mean step shifts, but the error is at the repeat (line 7).
  std::string e = load_error(rows({0, 0.1, 0.2, 0.3, 0.4, 0.4, 0.5, 0.6}));
  EXPECT_NE(e.find("line 7, column 1 't': expected a time after 0.4, got 0.4 (a repeated frame?"), std::string::npos)
      << e;
  // A missing frame: the step 0.3 -> 0.5 on line 6 is blamed, not the first (correct) step.
  e = load_error(rows({0, 0.1, 0.2, 0.3, 0.5, 0.6, 0.7}));
  EXPECT_NE(e.find("line 6, column 1 't': expected a uniform step of 0.1"), std::string::npos) << e;
}

TEST(MotionCsvHardening, OutOfRangeValuesAreReportedWithFileLineAndColumn) {
  std::string r = row(1.0 / 30);
  const std::size_t a = r.find(',') + 1, b = r.find(',', a);
  r.replace(a, b - a, "1e300");  // finite, but it would overflow the stats later
  const std::string text = header() + "\n" + row(0) + "\n" + r + "\n" + row(2.0 / 30) + "\n";
  const std::string e = load_error(text);
  EXPECT_NE(e.find("bad.csv: line 3, column 2 'left_hip_pitch': expected a value in [-6.28318531, 6.28318531] (rad), "
                   "got '1e300'"),
            std::string::npos)
      << e;
  std::string r2 = row(1.0 / 30);
  r2.replace(r2.rfind(','), std::string::npos, ",1e5");
  EXPECT_NE(load_error(header() + "\n" + row(0) + "\n" + r2 + "\n").find("column 36 'root_z': expected a value in"),
            std::string::npos);
}

TEST(MotionCsvHardening, ClipPathsStayInsideTheDataFolder) {
  const std::string head = "file,fps,frames,motion_type,label\n";
  for (const std::string bad : {"../../../etc/hostname", "/etc/hostname", "a/../../b.csv", "a\\b.csv", "./a.csv", "a//b.csv"}) {
    const std::string e = error_of([&] { (void)wbwam::io::parse_motion_index(head + "\"" + bad + "\",30,4,x,y\n", "idx"); });
    EXPECT_NE(e.find("idx: line 2, column 'file': expected a relative path inside the data folder"), std::string::npos)
        << bad << ": " << e;
  }
  EXPECT_EQ(wbwam::io::parse_motion_index(head + "sub/a.csv,30,4,x,y\n", "idx")[0].file, "sub/a.csv");
  // load_motion_clip refuses the same paths, and a symlink that leads out of the folder.
  const temp_dir outside, data;
  outside.write("c.csv", valid_text(4, 30));
  wbwam::io::motion_clip_entry e{"../c.csv", 30, 4, "x", "y"};
  EXPECT_NE(error_of([&] { (void)wbwam::io::load_motion_clip(data.path(), e); }).find("inside the data folder"),
            std::string::npos);
  fs::create_symlink(fs::path(outside.path()) / "c.csv", fs::path(data.path()) / "link.csv");
  e.file = "link.csv";
  EXPECT_NE(error_of([&] { (void)wbwam::io::load_motion_clip(data.path(), e); }).find("outside the data folder"),
            std::string::npos);
}
