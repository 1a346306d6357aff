// SPDX-License-Identifier: BSD-3-Clause
// A small PNG writer (8-bit grey or RGB, no interlace) for looking at decoded rollout frames. The
// zlib stream uses stored (uncompressed) deflate blocks, so no compression library is needed; the
// CRC-32 (ISO 3309, as PNG requires) and Adler-32 checksums are computed here.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "wbwam/config.hpp"
#include "wbwam/io/crc32.hpp"

namespace wbwam::io {

namespace png_detail {
inline void put32(std::vector<std::uint8_t>& out, std::uint32_t v) {
  for (int s = 24; s >= 0; s -= 8) out.push_back(static_cast<std::uint8_t>(v >> s));
}
}  // namespace png_detail

/// CRC-32 of bytes [p, p + n), continuing from `crc` (start with 0).
inline std::uint32_t crc32(const std::uint8_t* p, std::size_t n, std::uint32_t crc = 0) {
  return crc32_update(crc, p, n);
}

/// Adler-32 of bytes [p, p + n).
inline std::uint32_t adler32(const std::uint8_t* p, std::size_t n) {
  std::uint32_t a = 1, b = 0;
  for (std::size_t i = 0; i < n; ++i) {
    a = (a + p[i]) % 65521u;
    b = (b + a) % 65521u;
  }
  return (b << 16u) | a;
}

/// The PNG file of an 8-bit image: `pixels` row-major, `channels` interleaved (1 = grey, 3 = RGB).
inline std::vector<std::uint8_t> encode_png(const std::vector<std::uint8_t>& pixels, int width, int height,
                                            int channels) {
  WBWAM_CHECK(width > 0 && height > 0, "encode_png: expected a positive size, got ", width, "x", height);
  WBWAM_CHECK(channels == 1 || channels == 3, "encode_png: expected 1 or 3 channels, got ", channels);
  const std::size_t row = static_cast<std::size_t>(width) * static_cast<std::size_t>(channels);
  WBWAM_CHECK(pixels.size() == row * static_cast<std::size_t>(height), "encode_png: expected ",
              row * static_cast<std::size_t>(height), " pixel bytes, got ", pixels.size());
  // Raw scanlines, each with filter type 0.
  std::vector<std::uint8_t> raw;
  raw.reserve((row + 1) * static_cast<std::size_t>(height));
  for (int y = 0; y < height; ++y) {
    raw.push_back(0);
    raw.insert(raw.end(), pixels.begin() + static_cast<std::ptrdiff_t>(row * static_cast<std::size_t>(y)),
               pixels.begin() + static_cast<std::ptrdiff_t>(row * static_cast<std::size_t>(y + 1)));
  }
  // zlib: CMF/FLG (deflate, 32K window, check bits), stored blocks of ≤ 65535 bytes, Adler-32.
  std::vector<std::uint8_t> z{0x78, 0x01};
  std::size_t pos = 0;
  do {
    const std::size_t len = std::min<std::size_t>(65535, raw.size() - pos);
    const bool last = pos + len == raw.size();
    z.push_back(last ? 1 : 0);
    z.push_back(static_cast<std::uint8_t>(len & 0xffu));
    z.push_back(static_cast<std::uint8_t>(len >> 8u));
    z.push_back(static_cast<std::uint8_t>(~len & 0xffu));
    z.push_back(static_cast<std::uint8_t>((~len >> 8u) & 0xffu));
    z.insert(z.end(), raw.begin() + static_cast<std::ptrdiff_t>(pos),
             raw.begin() + static_cast<std::ptrdiff_t>(pos + len));
    pos += len;
  } while (pos < raw.size());
  png_detail::put32(z, adler32(raw.data(), raw.size()));

  std::vector<std::uint8_t> out{0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  const auto chunk = [&out](const char* type, const std::vector<std::uint8_t>& data) {
    png_detail::put32(out, static_cast<std::uint32_t>(data.size()));
    const std::size_t start = out.size();
    out.insert(out.end(), type, type + 4);
    out.insert(out.end(), data.begin(), data.end());
    png_detail::put32(out, crc32(out.data() + start, out.size() - start));
  };
  std::vector<std::uint8_t> ihdr;
  png_detail::put32(ihdr, static_cast<std::uint32_t>(width));
  png_detail::put32(ihdr, static_cast<std::uint32_t>(height));
  ihdr.insert(ihdr.end(), {8, static_cast<std::uint8_t>(channels == 3 ? 2 : 0), 0, 0, 0});
  chunk("IHDR", ihdr);
  chunk("IDAT", z);
  chunk("IEND", {});
  return out;
}

/// 8-bit pixels of a frame [H, W·channels] with values in [0, 1] (clamped, rounded to nearest).
template <class Derived>
std::vector<std::uint8_t> to_pixels8(const Eigen::MatrixBase<Derived>& frame) {
  std::vector<std::uint8_t> px;
  px.reserve(static_cast<std::size_t>(frame.size()));
  for (Eigen::Index r = 0; r < frame.rows(); ++r)
    for (Eigen::Index c = 0; c < frame.cols(); ++c) {
      const double v = std::clamp(static_cast<double>(frame(r, c)), 0.0, 1.0);
      px.push_back(static_cast<std::uint8_t>(std::lround(v * 255.0)));
    }
  return px;
}

/// Write an 8-bit PNG file (see encode_png). Throws wbwam::error if the file cannot be written.
inline void write_png(const std::string& path, const std::vector<std::uint8_t>& pixels, int width, int height,
                      int channels) {
  const auto bytes = encode_png(pixels, width, height, channels);
  std::ofstream f(path, std::ios::binary);
  WBWAM_CHECK(f.good(), "write_png: cannot open '", path, "' for writing");
  f.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  WBWAM_CHECK(f.good(), "write_png: failed writing '", path, "'");
}

}  // namespace wbwam::io
