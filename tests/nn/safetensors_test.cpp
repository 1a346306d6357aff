// SPDX-License-Identifier: BSD-3-Clause
// safetensors: round trips, half-precision reads, and every rejection path.
#include "wbwam/io/safetensors.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>

#include "gradcheck.hpp"

using namespace wbwam;
using namespace wbwam::nn;
using test::mat;

namespace {

using bytes = std::vector<unsigned char>;

/// A file built by hand: length prefix, the header text verbatim, then the data bytes.
bytes make_file(const std::string& header, const bytes& data) {
  bytes out;
  out.reserve(8 + header.size() + data.size());
  const std::uint64_t n = header.size();
  for (int i = 0; i < 8; ++i) out.push_back(static_cast<unsigned char>((n >> (8 * i)) & 0xff));
  for (char c : header) out.push_back(static_cast<unsigned char>(c));
  for (unsigned char c : data) out.push_back(c);
  return out;
}

bytes f32_bytes(std::initializer_list<float> v) {
  bytes out(4 * v.size());
  std::size_t i = 0;
  for (float f : v) std::memcpy(out.data() + 4 * i++, &f, 4);
  return out;
}

/// Expect parse (and, with a registry, load) to throw a wbwam::error whose message contains `needle`.
void expect_rejected(const bytes& file, const std::string& needle, io::safetensors_limits limits = {}) {
  try {
    (void)io::safetensors_file::parse(file, limits);
    ADD_FAILURE() << "accepted a malformed file (expected an error containing '" << needle << "')";
  } catch (const wbwam::error& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
  }
}

void fill_registry(parameter_registry<double>& reg, pcg32& g) {
  reg.add("blocks.0.self_attn.q.weight", {3, 4});
  reg.add("blocks.0.self_attn.q.bias", {3});
  reg.add("blocks.0.modulation", {1, 6, 2});
  reg.add("scalar", {});
  for (auto& p : reg) p.value = test::random_matrix(g, p.value.rows(), p.value.cols());
}

}  // namespace

using io::safetensors_limits;

TEST(Safetensors, RoundTripF64AndF32WithMetadata) {
  pcg32 g(60);
  parameter_registry<double> a;
  fill_registry(a, g);
  const std::map<std::string, std::string> meta{{"model_config", R"({"dim": 4})"}, {"normalizer", "q01/q99"}};
  const auto file64 = io::serialize_safetensors(a, meta, io::dtype::f64);
  // 8-byte length, header padded so the data starts at a multiple of 8.
  std::uint64_t n = 0;
  for (int i = 7; i >= 0; --i) n = (n << 8) | file64[static_cast<std::size_t>(i)];
  EXPECT_EQ((8 + n) % 8, 0u);
  EXPECT_EQ(file64.size(), 8 + n + 8 * static_cast<std::uint64_t>(a.numel()));
  const auto parsed = io::safetensors_file::parse(file64);
  EXPECT_EQ(parsed.metadata(), meta);
  EXPECT_EQ(parsed.metadata("normalizer"), "q01/q99");
  EXPECT_THROW((void)parsed.metadata("layout"), wbwam::error);
  EXPECT_EQ(parsed.tensor("blocks.0.modulation").shape, (std::vector<std::int64_t>{1, 6, 2}));
  EXPECT_TRUE(parsed.tensor("scalar").shape.empty());
  parameter_registry<double> b;
  pcg32 g2(61);
  fill_registry(b, g2);
  io::load_safetensors(parsed, b);
  for (std::size_t i = 0; i < a.size(); ++i) EXPECT_EQ((a[i].value - b[i].value).cwiseAbs().maxCoeff(), 0.0);

  // F32 to disk and back: exact up to float rounding.
  const std::string path = ::testing::TempDir() + "wbwam_nn_roundtrip.safetensors";
  io::save_safetensors(path, a, meta);
  parameter_registry<float> c;
  c.add("blocks.0.self_attn.q.weight", {3, 4});
  c.add("blocks.0.self_attn.q.bias", {3});
  c.add("blocks.0.modulation", {1, 6, 2});
  c.add("scalar", {});
  const auto meta2 = io::load_safetensors(path, c);
  EXPECT_EQ(meta2, meta);
  for (std::size_t i = 0; i < a.size(); ++i)
    EXPECT_EQ((a[i].value.cast<float>() - c[i].value).cwiseAbs().maxCoeff(), 0.0f) << a[i].name;
  std::remove(path.c_str());
}

TEST(Safetensors, ReadsF16AndBf16) {
  // F16: 1.0 = 0x3c00, -2.5 = 0xc100, 2^-24 (smallest subnormal) = 0x0001, 65504 = 0x7bff.
  // BF16: 1.0 = 0x3f80, -0.15625 = 0xbe20.
  const bytes data{0x00, 0x3c, 0x00, 0xc1, 0x01, 0x00, 0xff, 0x7b, 0x80, 0x3f, 0x20, 0xbe};
  const auto file = io::safetensors_file::parse(make_file(
      R"({"h":{"dtype":"F16","shape":[2,2],"data_offsets":[0,8]},"b":{"dtype":"BF16","shape":[2],"data_offsets":[8,12]}})",
      data));
  double h[4], b[2];
  file.copy_values(file.tensor("h"), h);
  file.copy_values(file.tensor("b"), b);
  EXPECT_EQ(h[0], 1.0);
  EXPECT_EQ(h[1], -2.5);
  EXPECT_EQ(h[2], std::ldexp(1.0, -24));
  EXPECT_EQ(h[3], 65504.0);
  EXPECT_EQ(b[0], 1.0);
  EXPECT_EQ(b[1], -0.15625);
  // Every finite half converts exactly and round-trips through float's high bits.
  for (unsigned u = 0; u < 0x10000u; ++u) {
    const auto x = static_cast<std::uint16_t>(u);
    const float f = io::detail::half_to_float(x);
    if (((u >> 10) & 0x1f) == 0x1f) {
      EXPECT_FALSE(std::isfinite(f));
      continue;
    }
    const int e = static_cast<int>((u >> 10) & 0x1f);
    const double m = static_cast<double>(u & 0x3ff);
    const double expect = (u & 0x8000 ? -1.0 : 1.0) * (e == 0 ? std::ldexp(m, -24) : std::ldexp(1024.0 + m, e - 25));
    ASSERT_EQ(static_cast<double>(f), expect) << std::hex << u;
  }
}

TEST(Safetensors, RejectsMalformedFiles) {
  const bytes two = f32_bytes({1.0f, 2.0f});
  const std::string ok = R"({"a":{"dtype":"F32","shape":[2],"data_offsets":[0,8]}})";
  ASSERT_NO_THROW((void)io::safetensors_file::parse(make_file(ok, two)));
  expect_rejected(bytes{1, 2, 3}, "truncated file");
  auto file = make_file(ok, two);
  file.resize(20);
  expect_rejected(file, "truncated file");
  // A header length beyond the cap is rejected before anything is read.
  bytes huge(16, 0);
  huge[3] = 0x10;  // 256 MB
  expect_rejected(huge, "exceeds the limit");
  safetensors_limits tight;
  tight.max_header_bytes = 16;
  expect_rejected(make_file(ok, two), "exceeds the limit", tight);
  expect_rejected(make_file("[1, 2]", {}), "JSON object");
  expect_rejected(make_file(R"({"a": )", two), "malformed JSON");
  expect_rejected(make_file(R"({"a":{"dtype":"F33","shape":[2],"data_offsets":[0,8]}})", two), "unknown dtype 'F33'");
  expect_rejected(make_file(R"({"a":{"dtype":"I32","shape":[2],"data_offsets":[0,8]}})", two), "not supported");
  expect_rejected(make_file(R"({"a":{"dtype":"F32","shape":[2],"data_offsets":[0,12]}})", two), "out of range");
  expect_rejected(make_file(R"({"a":{"dtype":"F32","shape":[3],"data_offsets":[0,8]}})", two), "needs 12");
  expect_rejected(make_file(R"({"a":{"dtype":"F32","shape":[-2],"data_offsets":[0,8]}})", two), "non-negative");
  expect_rejected(make_file(R"({"a":{"dtype":"F32","shape":[2.5],"data_offsets":[0,8]}})", two), "non-negative");
  expect_rejected(make_file(R"({"a":{"dtype":"F32","shape":[4294967296,4294967296],"data_offsets":[0,8]}})", two),
                  "does not fit");
  expect_rejected(make_file(R"({"a":{"dtype":"F32","shape":[2]}})", two), "data_offsets");
  expect_rejected(make_file(R"({"a":{"dtype":"F32","shape":[2],"data_offsets":[0,8],"x":1}})", two),
                  "unexpected field");
  expect_rejected(make_file(R"({"a":{"dtype":"F32","shape":[1],"data_offsets":[0,4]},)"
                            R"("b":{"dtype":"F32","shape":[1],"data_offsets":[2,6]}})",
                            two),
                  "overlaps tensor 'a'");
  expect_rejected(make_file(R"({"a":{"dtype":"F32","shape":[1],"data_offsets":[4,8]}})", two), "hole");
  expect_rejected(make_file(R"({"a":{"dtype":"F32","shape":[1],"data_offsets":[0,4]}})", two), "trailing bytes");
  expect_rejected(make_file(R"({"a":{"dtype":"F32","shape":[1],"data_offsets":[0,4]},)"
                            R"("a":{"dtype":"F32","shape":[1],"data_offsets":[4,8]}})",
                            two),
                  "duplicate key 'a'");
  expect_rejected(make_file(R"({"__metadata__":{"k":3},"a":{"dtype":"F32","shape":[2],"data_offsets":[0,8]}})", two),
                  "expected a string");
  // NaN / inf values are rejected when the values are read, naming the tensor.
  const auto nan_file = io::safetensors_file::parse(make_file(ok, f32_bytes({1.0f, std::nanf("")})));
  double out[2];
  try {
    nan_file.copy_values(nan_file.tensor("a"), out);
    ADD_FAILURE() << "accepted NaN";
  } catch (const wbwam::error& e) {
    EXPECT_NE(std::string(e.what()).find("tensor 'a': element 1"), std::string::npos) << e.what();
  }
}

TEST(Safetensors, RejectsValuesThatOverflowTheScalar) {
  bytes data(8);
  const double big = 1e300;
  std::memcpy(data.data(), &big, 8);
  const auto file =
      io::safetensors_file::parse(make_file(R"({"x":{"dtype":"F64","shape":[1],"data_offsets":[0,8]}})", data));
  double as_double = 0;
  file.copy_values(file.tensor("x"), &as_double);
  EXPECT_EQ(as_double, 1e300);
  parameter_registry<float> reg;
  reg.add("x", {1});
  try {
    io::load_safetensors(file, reg);
    ADD_FAILURE() << "accepted 1e300 into float";
  } catch (const wbwam::error& e) {
    EXPECT_NE(std::string(e.what()).find("tensor 'x': element 0"), std::string::npos) << e.what();
  }
}

TEST(Safetensors, LoadChecksTheRegistryAndLeavesItUnchangedOnFailure) {
  const std::string hdr =
      R"({"w":{"dtype":"F32","shape":[2,1],"data_offsets":[0,8]},"b":{"dtype":"F32","shape":[1],"data_offsets":[8,12]}})";
  const auto file = io::safetensors_file::parse(make_file(hdr, f32_bytes({1.0f, 2.0f, 3.0f})));
  parameter_registry<double> good;
  good.add("w", {2, 1});
  good.add("b", {1});
  io::load_safetensors(file, good);
  EXPECT_EQ(good.get("w").value(1, 0), 2.0);
  EXPECT_EQ(good.get("b").value(0, 0), 3.0);

  parameter_registry<double> misshaped;
  misshaped.add("b", {1});
  misshaped.add("w", {1, 2});
  misshaped.get("b").value(0, 0) = -7.0;
  EXPECT_THROW(io::load_safetensors(file, misshaped), wbwam::error);
  EXPECT_EQ(misshaped.get("b").value(0, 0), -7.0);  // nothing was overwritten
  try {
    io::load_safetensors(file, misshaped);
  } catch (const wbwam::error& e) {
    EXPECT_NE(std::string(e.what()).find("tensor 'w': shape [2, 1] in the file, the model expects [1, 2]"),
              std::string::npos)
        << e.what();
  }
  parameter_registry<double> missing;
  missing.add("w", {2, 1});
  missing.add("c", {1});
  EXPECT_THROW(io::load_safetensors(file, missing), wbwam::error);
  parameter_registry<double> fewer;
  fewer.add("w", {2, 1});
  EXPECT_THROW(io::load_safetensors(file, fewer), wbwam::error);  // strict: 'b' is unexpected
  io::load_safetensors(file, fewer, io::load_options{false});
  EXPECT_EQ(fewer.get("w").value(0, 0), 1.0);
  // Writing refuses NaN parameters and the reserved name.
  parameter_registry<double> bad;
  bad.add("x", {2}).value(0, 1) = std::numeric_limits<double>::infinity();
  EXPECT_THROW((void)io::serialize_safetensors(bad), wbwam::error);
  EXPECT_THROW((void)io::safetensors_file::read("/nonexistent/wbwam.safetensors"), wbwam::error);
}
