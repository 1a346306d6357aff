// SPDX-License-Identifier: BSD-3-Clause
// The PNG writer: checksums against published check values, and files re-read by an independent
// reader here (signature, chunk CRCs, IHDR, stored deflate blocks, Adler-32, pixels) and, when
// /usr/bin/python3 is present, by Python's zlib.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iterator>

#include "wbwam/io/png.hpp"

using namespace wbwam;

namespace {

std::uint32_t be32(const std::vector<std::uint8_t>& b, std::size_t i) {
  return (std::uint32_t{b[i]} << 24) | (std::uint32_t{b[i + 1]} << 16) | (std::uint32_t{b[i + 2]} << 8) | b[i + 3];
}

// Bitwise CRC-32 (no table), independent of the writer's table-driven one.
std::uint32_t slow_crc(const std::uint8_t* p, std::size_t n) {
  std::uint32_t c = 0xffffffffu;
  for (std::size_t i = 0; i < n; ++i) {
    c ^= p[i];
    for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xedb88320u & (0u - (c & 1u)));
  }
  return ~c;
}

struct decoded {
  int width = 0, height = 0, color = -1, blocks = 0;
  std::vector<std::uint8_t> pixels;
};

decoded read_stored_png(const std::vector<std::uint8_t>& f) {
  decoded d;
  const std::uint8_t sig[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  EXPECT_TRUE(std::equal(sig, sig + 8, f.begin()));
  std::size_t i = 8;
  std::vector<std::uint8_t> z;
  bool end = false;
  while (i + 12 <= f.size()) {
    const std::uint32_t len = be32(f, i);
    const std::string type(f.begin() + static_cast<std::ptrdiff_t>(i + 4), f.begin() + static_cast<std::ptrdiff_t>(i + 8));
    EXPECT_EQ(be32(f, i + 8 + len), slow_crc(f.data() + i + 4, len + 4)) << type;
    if (type == "IHDR") {
      d.width = static_cast<int>(be32(f, i + 8));
      d.height = static_cast<int>(be32(f, i + 12));
      EXPECT_EQ(f[i + 16], 8);
      d.color = f[i + 17];
    } else if (type == "IDAT") {
      z.insert(z.end(), f.begin() + static_cast<std::ptrdiff_t>(i + 8), f.begin() + static_cast<std::ptrdiff_t>(i + 8 + len));
    } else if (type == "IEND") {
      end = true;
    }
    i += 12 + len;
  }
  EXPECT_TRUE(end);
  EXPECT_EQ(i, f.size());
  EXPECT_EQ(((z[0] << 8) | z[1]) % 31, 0);
  EXPECT_EQ(z[0] & 0x0f, 8);  // deflate
  std::vector<std::uint8_t> raw;
  std::size_t p = 2;
  for (bool last = false; !last;) {
    last = z[p] & 1;
    EXPECT_EQ(z[p] >> 1, 0);  // stored
    const unsigned len = z[p + 1] | (z[p + 2] << 8), nlen = z[p + 3] | (z[p + 4] << 8);
    EXPECT_EQ(len ^ 0xffffu, nlen);
    raw.insert(raw.end(), z.begin() + static_cast<std::ptrdiff_t>(p + 5), z.begin() + static_cast<std::ptrdiff_t>(p + 5 + len));
    p += 5 + len;
    ++d.blocks;
  }
  // Adler-32 by its definition.
  std::uint64_t a = 1, b = 0;
  for (auto c : raw) {
    a = (a + c) % 65521;
    b = (b + a) % 65521;
  }
  EXPECT_EQ(be32(z, p), static_cast<std::uint32_t>((b << 16) | a));
  const int ch = d.color == 2 ? 3 : 1;
  const std::size_t row = static_cast<std::size_t>(d.width * ch);
  for (int y = 0; y < d.height; ++y) {
    EXPECT_EQ(raw[static_cast<std::size_t>(y) * (row + 1)], 0);
    d.pixels.insert(d.pixels.end(), raw.begin() + static_cast<std::ptrdiff_t>(y * (row + 1) + 1),
                    raw.begin() + static_cast<std::ptrdiff_t>((y + 1) * (row + 1)));
  }
  return d;
}

}  // namespace

TEST(Png, ChecksumsMatchPublishedCheckValues) {
  const std::string s = "123456789";
  const auto* p = reinterpret_cast<const std::uint8_t*>(s.data());
  EXPECT_EQ(io::crc32(p, 9), 0xcbf43926u);    // the CRC-32 check value
  EXPECT_EQ(io::adler32(p, 9), 0x091e01deu);  // Adler-32 of "123456789"
  const std::uint8_t iend[4] = {'I', 'E', 'N', 'D'};
  EXPECT_EQ(io::crc32(iend, 4), 0xae426082u);  // every PNG's IEND CRC
}

TEST(Png, RgbFileDecodesToTheSamePixels) {
  Eigen::MatrixXd frame(5, 7 * 3);
  for (int r = 0; r < 5; ++r)
    for (int c = 0; c < 21; ++c) frame(r, c) = (r * 21 + c) / 104.0 * 1.2 - 0.1;  // clamps at both ends
  const auto px = io::to_pixels8(frame);
  EXPECT_EQ(px.front(), 0);
  EXPECT_EQ(px.back(), 255);
  EXPECT_EQ(px[52], static_cast<std::uint8_t>(std::lround((52 / 104.0 * 1.2 - 0.1) * 255)));
  const auto bytes = io::encode_png(px, 7, 5, 3);
  const auto d = read_stored_png(bytes);
  EXPECT_EQ(d.width, 7);
  EXPECT_EQ(d.height, 5);
  EXPECT_EQ(d.color, 2);
  EXPECT_EQ(d.pixels, px);
}

TEST(Png, LargeGreyImageSpansSeveralStoredBlocksAndPythonReadsIt) {
  const int w = 300, h = 250;  // 250 · 301 = 75250 raw bytes > 65535
  std::vector<std::uint8_t> px(static_cast<std::size_t>(w * h));
  for (std::size_t i = 0; i < px.size(); ++i) px[i] = static_cast<std::uint8_t>((i * 7919u) >> 3);
  const auto d = read_stored_png(io::encode_png(px, w, h, 1));
  EXPECT_EQ(d.blocks, 2);
  EXPECT_EQ(d.color, 0);
  EXPECT_EQ(d.pixels, px);
  const std::string path = ::testing::TempDir() + "wbwam_png_test.png";
  io::write_png(path, px, w, h, 1);
  std::ifstream f(path, std::ios::binary);
  const std::vector<std::uint8_t> file((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  EXPECT_EQ(file, io::encode_png(px, w, h, 1));
  if (std::ifstream("/usr/bin/python3").good()) {
    // Python's zlib inflates the IDAT and checks the pixel sum (and zlib's own Adler check).
    std::uint64_t sum = 0;
    for (auto v : px) sum += v;
    const std::string cmd =
        "/usr/bin/python3 -c \"import zlib,struct,sys;b=open('" + path +
        "','rb').read();i=8;z=b''\n"
        "while i<len(b):\n"
        " n=struct.unpack('>I',b[i:i+4])[0];t=b[i+4:i+8]\n"
        " assert zlib.crc32(b[i+4:i+8+n])==struct.unpack('>I',b[i+8+n:i+12+n])[0]\n"
        " z+=b[i+8:i+8+n] if t==b'IDAT' else b'';i+=12+n\n"
        "r=zlib.decompress(z);w=" + std::to_string(w) + ";s=sum(sum(r[y*(w+1)+1:(y+1)*(w+1)]) for y in range(" +
        std::to_string(h) + "));sys.exit(0 if s==" + std::to_string(sum) + " else 1)\"";
    EXPECT_EQ(std::system(cmd.c_str()), 0);
  }
  std::remove(path.c_str());
  EXPECT_THROW(io::encode_png(px, w, h, 3), wbwam::error);
  EXPECT_THROW(io::write_png("/nonexistent-dir/x.png", px, w, h, 1), wbwam::error);
}
