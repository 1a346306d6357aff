// SPDX-License-Identifier: BSD-3-Clause
// Training logs: the progress line, the throughput/ETA meter, the CSV log (flushed per row, a
// crash's partial line ignored, a resume drops the rows after the checkpoint), and the SVG loss
// curves (well-formed, finite coordinates inside the plot, one polyline per term, legend and axis
// labels, log scale; rendered to PNG by rsvg-convert when it is installed).
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include <unistd.h>

#include <gtest/gtest.h>

#include "error_of.hpp"
#include "wbwam/train/log.hpp"

namespace {

using namespace wbwam::train;
using wbwam::test::error_of;
namespace fs = std::filesystem;

struct temp_dir {
  fs::path path = fs::temp_directory_path() / ("wbwam_log_test_" + std::to_string(::getpid()));
  temp_dir() { fs::create_directories(path); }
  ~temp_dir() { fs::remove_all(path); }
  std::string file(const std::string& name) const { return (path / name).string(); }
};

std::string slurp(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::ostringstream b;
  b << f.rdbuf();
  return b.str();
}

TEST(TrainLog, ProgressLine) {
  const loss_term terms[] = {{"loss", 0.123456}, {"action", 0.1}, {"fk", 0.0134}};
  progress_info p;
  p.step = 120;
  p.total_steps = 2000;
  p.terms = terms;
  p.lr = 1e-4;
  p.samples_per_second = 385.24;
  p.eta_seconds = 72.4;
  EXPECT_EQ(format_progress(p), "step  120/2000 | loss 0.1235 | action 0.1 | fk 0.0134 | lr 1.00e-04 | 385.2 samples/s | ETA 1m12s");
  const loss_term bad[] = {{"loss", std::numeric_limits<double>::quiet_NaN()}};
  p.terms = bad;
  p.eta_seconds = std::numeric_limits<double>::infinity();
  EXPECT_EQ(format_progress(p), "step  120/2000 | loss nan | lr 1.00e-04 | 385.2 samples/s | ETA ?");
  EXPECT_EQ(format_duration(0.4), "0s");
  EXPECT_EQ(format_duration(59.6), "1m00s");
  EXPECT_EQ(format_duration(3723), "1h02m03s");
  EXPECT_EQ(format_duration(-1), "?");
}

TEST(TrainLog, ThroughputAndEta) {
  const throughput_meter m(100, 10.0, 16);  // resumed at step 100, at t = 10 s, batch 16
  EXPECT_EQ(m.samples_per_second(100, 11.0), 0.0);
  EXPECT_TRUE(std::isinf(m.eta_seconds(100, 200, 11.0)));
  EXPECT_DOUBLE_EQ(m.samples_per_second(150, 15.0), 50.0 * 16 / 5.0);
  EXPECT_DOUBLE_EQ(m.eta_seconds(150, 200, 15.0), 50 * 0.1);
  EXPECT_EQ(m.eta_seconds(250, 200, 15.0), 0.0);
  EXPECT_NE(error_of([] { throughput_meter(0, 0.0, 0); }).find("batch_size >= 1"), std::string::npos);
}

TEST(TrainLog, CsvIsFlushedPerRowAndReadsBack) {
  temp_dir d;
  const std::string path = d.file("loss.csv");
  csv_logger log(path, {"loss", "action", "fk", "lr"});
  EXPECT_EQ(slurp(path), "step,loss,action,fk,lr\n");
  const double r1[] = {0.5, 0.25, 0.125, 1e-4};
  const double r2[] = {0.1 + 0.2, std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity(), 2e-4};
  log.write(10, r1);
  log.write(20, r2);
  // still open: what is on disk already holds both rows
  EXPECT_EQ(slurp(path), "step,loss,action,fk,lr\n10,0.5,0.25,0.125,1e-04\n20,0.30000000000000004,nan,inf,2e-04\n");
  const csv_log back = read_csv_log(path);
  EXPECT_EQ(back.columns, (std::vector<std::string>{"loss", "action", "fk", "lr"}));
  EXPECT_EQ(back.steps, (std::vector<long>{10, 20}));
  EXPECT_EQ(back.rows[0][3], 1e-4);
  EXPECT_EQ(back.rows[1][0], 0.1 + 0.2);  // bit-exact
  EXPECT_TRUE(std::isnan(back.rows[1][1]));
  EXPECT_TRUE(std::isinf(back.rows[1][2]));
  const double short_row[] = {1.0};
  EXPECT_NE(error_of([&] { log.write(30, short_row); }).find("expected 4 values (one per column), got 1"), std::string::npos);
  EXPECT_NE(error_of([&] { csv_logger bad(d.file("b.csv"), {"loss", "step"}); }).find("other than 'step'"), std::string::npos);
  EXPECT_NE(error_of([&] { csv_logger bad(d.file("b.csv"), {"a,b"}); }).find("without ','"), std::string::npos);
  EXPECT_NE(error_of([&] { csv_logger bad(d.file("b.csv"), {"a", "a"}); }).find("duplicate column 'a'"), std::string::npos);
  EXPECT_NE(error_of([&] { csv_logger bad(d.file("missing/b.csv"), {"a"}); }).find("could not create the file"), std::string::npos);
}

TEST(TrainLog, CrashLeavesAValidPrefixAndResumeDropsLaterRows) {
  temp_dir d;
  const std::string path = d.file("loss.csv");
  {
    csv_logger log(path, {"loss", "fk"});
    for (long s = 10; s <= 50; s += 10) {
      const double v[] = {1.0 / double(s), 0.5};
      log.write(s, v);
    }
  }
  std::ofstream(path, std::ios::app) << "60,0.01";  // a crash in the middle of a row
  const csv_log crashed = read_csv_log(path);
  EXPECT_EQ(crashed.steps, (std::vector<long>{10, 20, 30, 40, 50}));
  {
    csv_logger log = csv_logger::resume(path, {"loss", "fk"}, 40);  // the checkpoint was at step 40
    const double v[] = {0.02, 0.25};
    log.write(50, v);
  }
  const csv_log resumed = read_csv_log(path);
  EXPECT_EQ(resumed.steps, (std::vector<long>{10, 20, 30, 50}));
  EXPECT_EQ(resumed.rows.back()[1], 0.25);
  EXPECT_EQ(resumed.rows[1][0], 1.0 / 20.0);  // rewritten rows keep their values exactly
  EXPECT_NE(error_of([&] { (void)csv_logger::resume(path, {"loss"}, 40); })
                .find("expected the header 'step,loss', the file has 'step,loss,fk'"),
            std::string::npos);
  EXPECT_NE(error_of([&] { (void)csv_logger::resume(d.file("none.csv"), {"loss"}, 0); }).find("could not open"),
            std::string::npos);
  std::ofstream(d.file("bad.csv")) << "step,loss\n10,abc\n";
  EXPECT_NE(error_of([&] { (void)read_csv_log(d.file("bad.csv")); }).find("line 2: expected a number, got 'abc'"),
            std::string::npos);
  EXPECT_NE(error_of([&] { (void)read_csv_log(d.path.string()); }).find("is a directory"), std::string::npos);
}

// --- SVG checks -----------------------------------------------------------------------------------

struct svg_element {
  std::string name;
  std::vector<std::pair<std::string, std::string>> attributes;
  std::string attribute(const std::string& a) const {
    for (const auto& [k, v] : attributes)
      if (k == a) return v;
    return "";
  }
};

// A strict-enough XML reader for our own output: balanced tags, quoted attributes, escaped text.
// Returns the start tags in document order; fails the test on any violation.
std::vector<svg_element> parse_svg(const std::string& s) {
  std::vector<svg_element> elements;
  std::vector<std::string> open;
  std::size_t i = 0;
  auto text_ok = [](std::string_view t) {
    for (std::size_t k = 0; k < t.size(); ++k)
      if (t[k] == '&') {
        const auto semi = t.find(';', k);
        if (semi == std::string_view::npos || semi - k > 6) return false;
      }
    return true;
  };
  while (i < s.size()) {
    const std::size_t lt = s.find('<', i);
    if (lt == std::string::npos) {
      EXPECT_TRUE(text_ok(std::string_view(s).substr(i)));
      break;
    }
    EXPECT_TRUE(text_ok(std::string_view(s).substr(i, lt - i)));
    const std::size_t gt = s.find('>', lt);
    EXPECT_NE(gt, std::string::npos);
    if (gt == std::string::npos) break;
    std::string tag = s.substr(lt + 1, gt - lt - 1);
    i = gt + 1;
    if (tag.starts_with("?")) continue;
    if (tag.starts_with("/")) {
      EXPECT_FALSE(open.empty()) << "closing </" << tag << "> with nothing open";
      if (open.empty()) continue;
      EXPECT_EQ(open.back(), tag.substr(1));
      open.pop_back();
      continue;
    }
    const bool self_closing = tag.ends_with("/");
    if (self_closing) tag.pop_back();
    svg_element e;
    std::size_t k = tag.find_first_of(" \n");
    e.name = tag.substr(0, k);
    while (k != std::string::npos && k < tag.size()) {
      while (k < tag.size() && (tag[k] == ' ' || tag[k] == '\n')) ++k;
      if (k >= tag.size()) break;
      const std::size_t eq = tag.find('=', k);
      EXPECT_NE(eq, std::string::npos) << tag;
      if (eq == std::string::npos) break;
      EXPECT_EQ(tag[eq + 1], '"') << tag;
      const std::size_t close = tag.find('"', eq + 2);
      EXPECT_NE(close, std::string::npos) << tag;
      if (close == std::string::npos) break;
      e.attributes.emplace_back(tag.substr(k, eq - k), tag.substr(eq + 2, close - eq - 2));
      k = close + 1;
    }
    if (!self_closing) open.push_back(e.name);
    elements.push_back(std::move(e));
  }
  EXPECT_TRUE(open.empty()) << "unclosed <" << (open.empty() ? "" : open.back()) << ">";
  return elements;
}

std::vector<double> numbers_in(const std::string& s) {
  std::vector<double> out;
  std::string t = s;
  for (char& c : t)
    if (c == ',') c = ' ';
  std::istringstream in(t);
  std::string tok;
  while (in >> tok) {
    std::size_t used = 0;
    double x = std::nan("");
    try {
      x = std::stod(tok, &used);
    } catch (...) {
    }
    EXPECT_EQ(used, tok.size()) << "not a number: '" << tok << "'";
    out.push_back(x);
  }
  return out;
}

std::vector<curve> sample_curves(int n = 200) {
  curve loss{"loss", {}, {}}, fk{"fk <weighted> & clipped", {}, {}};
  for (int i = 1; i <= n; ++i) {
    loss.x.push_back(10.0 * i);
    loss.y.push_back(2.0 * std::exp(-0.02 * i) + 0.05);
    fk.x.push_back(10.0 * i);
    fk.y.push_back(0.3 * std::exp(-0.01 * i) + 0.01);
  }
  return {loss, fk};
}

void check_plot(const std::string& svg, std::size_t expected_polylines, const plot_options& o) {
  const std::vector<svg_element> elements = parse_svg(svg);
  ASSERT_FALSE(elements.empty());
  EXPECT_EQ(elements.front().name, "svg");
  double px = 0, py = 0, pw = 0, ph = 0;
  for (const svg_element& e : elements)
    if (e.name == "rect" && e.attribute("fill") == "none") {  // the frame of the plot area
      px = std::stod(e.attribute("x"));
      py = std::stod(e.attribute("y"));
      pw = std::stod(e.attribute("width"));
      ph = std::stod(e.attribute("height"));
    }
  ASSERT_GT(pw, 100);
  ASSERT_GT(ph, 100);
  std::size_t polylines = 0;
  for (const svg_element& e : elements) {
    for (const char* a : {"x", "y", "x1", "y1", "x2", "y2", "width", "height"}) {
      const std::string v = e.attribute(a);
      if (v.empty()) continue;
      for (double x : numbers_in(v)) EXPECT_TRUE(std::isfinite(x)) << e.name << " " << a << "=" << v;
    }
    if (e.name != "polyline") continue;
    ++polylines;
    const std::vector<double> p = numbers_in(e.attribute("points"));
    EXPECT_EQ(p.size() % 2, 0u);
    for (std::size_t k = 0; k + 1 < p.size(); k += 2) {
      EXPECT_TRUE(std::isfinite(p[k]) && std::isfinite(p[k + 1]));
      EXPECT_GE(p[k], px - 0.01);
      EXPECT_LE(p[k], px + pw + 0.01);
      EXPECT_GE(p[k + 1], py - 0.01);
      EXPECT_LE(p[k + 1], py + ph + 0.01);
    }
  }
  EXPECT_EQ(polylines, expected_polylines);
  EXPECT_NE(svg.find(">" + o.x_label + "</text>"), std::string::npos);
  EXPECT_NE(svg.find(">" + o.y_label + (o.log_y ? " (log scale)" : "") + "</text>"), std::string::npos);
  EXPECT_NE(svg.find(">" + o.title + "</text>"), std::string::npos);
}

TEST(TrainLog, SvgIsWellFormedWithOneCurvePerTerm) {
  const std::vector<curve> c = sample_curves();
  plot_options o;
  o.title = "stage III";
  const std::string svg = loss_curves_svg(c, o);
  check_plot(svg, 2, o);
  EXPECT_NE(svg.find(">fk &lt;weighted&gt; &amp; clipped</text>"), std::string::npos);  // legend, escaped
  EXPECT_NE(svg.find(">loss</text>"), std::string::npos);
  EXPECT_NE(svg.find(">2000</text>"), std::string::npos);  // an x tick label at the last step
  EXPECT_EQ(svg, loss_curves_svg(c, o));                   // deterministic
}

TEST(TrainLog, SvgLogScaleAndBrokenLines) {
  std::vector<curve> c = sample_curves();
  c[0].y[50] = std::nan("");  // a NaN breaks the loss curve in two
  c[1].y[80] = 0.0;           // a zero breaks the fk curve on the log axis only
  plot_options o;
  o.log_y = true;
  const std::string svg = loss_curves_svg(c, o);
  check_plot(svg, 4, o);
  EXPECT_NE(svg.find(">0.05</text>"), std::string::npos);  // 1-2-5 labels over two decades
  EXPECT_NE(svg.find(">0.1</text>"), std::string::npos);
  EXPECT_NE(svg.find(">1</text>"), std::string::npos);
  o.log_y = false;
  check_plot(loss_curves_svg(c, o), 3, o);
  // from a CSV log
  csv_log log;
  log.columns = {"a", "b"};
  log.steps = {1, 2, 3};
  log.rows = {{1.0, 2.0}, {0.5, 1.0}, {0.25, 0.5}};
  const std::vector<curve> from = curves_from_csv(log);
  ASSERT_EQ(from.size(), 2u);
  EXPECT_EQ(from[1].y, (std::vector<double>{2.0, 1.0, 0.5}));
  const std::string only_b[] = {"b"};
  EXPECT_EQ(curves_from_csv(log, only_b).size(), 1u);
  const std::string missing[] = {"z"};
  EXPECT_NE(error_of([&] { (void)curves_from_csv(log, missing); }).find("no column 'z'"), std::string::npos);
  // bad input
  EXPECT_NE(error_of([] { (void)loss_curves_svg(std::span<const curve>{}); }).find("at least one curve"), std::string::npos);
  curve mismatched{"m", {1, 2}, {1}};
  EXPECT_NE(error_of([&] { (void)loss_curves_svg(std::span<const curve>(&mismatched, 1)); }).find("has 2 x and 1 y"),
            std::string::npos);
  curve nothing{"n", {1, 2}, {-1, 0}};
  o.log_y = true;
  EXPECT_NE(error_of([&] { (void)loss_curves_svg(std::span<const curve>(&nothing, 1), o); }).find("no plottable point"),
            std::string::npos);
}

TEST(TrainLog, SvgRendersToPng) {
  if (std::system("command -v rsvg-convert >/dev/null 2>&1") != 0) GTEST_SKIP() << "rsvg-convert is not installed";
  temp_dir d;
  const std::vector<curve> c = sample_curves();
  for (bool log_y : {false, true}) {
    plot_options o;
    o.log_y = log_y;
    const std::string svg = d.file(log_y ? "log.svg" : "lin.svg"), png = d.file("out.png");
    write_loss_curves_svg(svg, c, o);
    const std::string cmd = "rsvg-convert -o '" + png + "' '" + svg + "' 2>&1";
    ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
    const std::string bytes = slurp(png);
    ASSERT_GT(bytes.size(), 1000u);
    EXPECT_EQ(bytes.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
    fs::remove(png);
  }
}

}  // namespace
