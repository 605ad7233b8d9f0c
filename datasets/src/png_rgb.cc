// 8-bit RGB PNG -> BGR cv::Mat with zlib, row by row (PNG spec, ISO/IEC 15948).
#include "png_rgb.h"

#include <zlib.h>

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <memory>

namespace corral::internal {
namespace {

uint32_t Be32(const uint8_t* p) {
  return uint32_t{p[0]} << 24 | uint32_t{p[1]} << 16 | uint32_t{p[2]} << 8 | uint32_t{p[3]};
}

// One chunk: its type and data within the file's bytes.
struct Chunk {
  uint32_t type = 0;
  const uint8_t* data = nullptr;
  uint32_t size = 0;
};

constexpr uint32_t Tag(const char (&s)[5]) {
  return uint32_t{static_cast<uint8_t>(s[0])} << 24 | uint32_t{static_cast<uint8_t>(s[1])} << 16 |
         uint32_t{static_cast<uint8_t>(s[2])} << 8 | uint32_t{static_cast<uint8_t>(s[3])};
}

// Reverses the row's filter in place (spec section 9.2): x is the filtered
// byte, a the byte one pixel (3 bytes) left, b the byte above, c above-left;
// `prior` is the previous row's reconstructed bytes (zeros for the first).
bool Unfilter(int filter, uint8_t* row, const uint8_t* prior, size_t n) {
  constexpr size_t kBpp = 3;
  switch (filter) {
    case 0:  // None
      return true;
    case 1:  // Sub: x + a
      for (size_t i = kBpp; i < n; ++i) row[i] = static_cast<uint8_t>(row[i] + row[i - kBpp]);
      return true;
    case 2:  // Up: x + b
      for (size_t i = 0; i < n; ++i) row[i] = static_cast<uint8_t>(row[i] + prior[i]);
      return true;
    case 3:  // Average: x + floor((a + b) / 2)
      for (size_t i = 0; i < kBpp; ++i) row[i] = static_cast<uint8_t>(row[i] + (prior[i] >> 1));
      for (size_t i = kBpp; i < n; ++i) {
        row[i] = static_cast<uint8_t>(row[i] + ((row[i - kBpp] + prior[i]) >> 1));
      }
      return true;
    case 4:  // Paeth: x + whichever of a, b, c is nearest p = a + b - c
      for (size_t i = 0; i < kBpp; ++i) row[i] = static_cast<uint8_t>(row[i] + prior[i]);
      for (size_t i = kBpp; i < n; ++i) {
        const int a = row[i - kBpp], b = prior[i], c = prior[i - kBpp];
        const int pa = std::abs(b - c), pb = std::abs(a - c), pc = std::abs(a + b - 2 * c);
        const int pred = pa <= pb && pa <= pc ? a : pb <= pc ? b : c;
        row[i] = static_cast<uint8_t>(row[i] + pred);
      }
      return true;
    default:
      return false;
  }
}

struct InflateEnd {
  void operator()(z_stream* z) const { inflateEnd(z); }
};

}  // namespace

bool DecodePngRgb(const std::vector<uint8_t>& bytes, cv::Mat* bgr) {
  static constexpr uint8_t kSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  if (bytes.size() < 8 || !std::equal(kSignature, kSignature + 8, bytes.begin())) {
    return false;
  }
  // The chunks, each CRC checked; IDAT's data is kept in order.
  std::vector<Chunk> idat;
  int width = 0, height = 0;
  bool ended = false;
  for (size_t at = 8; !ended;) {
    if (bytes.size() - at < 12) return false;
    const uint32_t size = Be32(&bytes[at]);
    if (size > bytes.size() - at - 12) return false;
    Chunk c{Be32(&bytes[at + 4]), &bytes[at + 8], size};
    const uLong crc = crc32(0, &bytes[at + 4], size + 4);
    if (crc != Be32(&bytes[at + 8 + size])) return false;
    at += 12 + size;
    const bool first = width == 0;
    if (first != (c.type == Tag("IHDR"))) return false;  // IHDR first, once
    if (c.type == Tag("IHDR")) {
      // width, height, bit depth 8, colour type 2 (RGB), compression,
      // filter method and interlace 0.
      if (size != 13 || c.data[8] != 8 || c.data[9] != 2 || c.data[10] || c.data[11] ||
          c.data[12]) {
        return false;
      }
      const uint32_t w = Be32(c.data), h = Be32(c.data + 4);
      if (w == 0 || h == 0 || w > (1u << 16) || h > (1u << 16)) return false;
      width = static_cast<int>(w);
      height = static_cast<int>(h);
    } else if (c.type == Tag("IDAT")) {
      idat.push_back(c);
    } else if (c.type == Tag("IEND")) {
      ended = true;
    } else if (c.type != Tag("tEXt") && c.type != Tag("zTXt") && c.type != Tag("iTXt") &&
               c.type != Tag("tIME") && c.type != Tag("pHYs")) {
      return false;
    }
  }
  if (idat.empty()) return false;

  std::unique_ptr<z_stream, InflateEnd> z;
  z_stream stream{};
  if (inflateInit(&stream) != Z_OK) return false;
  z.reset(&stream);
  bgr->create(height, width, CV_8UC3);
  const size_t n = 3 * static_cast<size_t>(width);
  // Two rows, each its filter byte and its bytes: this one and the previous
  // (zeros above the first), unfiltered as RGB, then stored as BGR.
  std::vector<uint8_t> a(1 + n, 0), b(1 + n, 0);
  uint8_t *row = a.data(), *prior = b.data();
  size_t next_chunk = 0;
  for (int y = 0; y < height; ++y) {
    stream.next_out = row;
    stream.avail_out = static_cast<uInt>(1 + n);
    while (stream.avail_out > 0) {
      if (stream.avail_in == 0) {
        if (next_chunk == idat.size()) return false;
        stream.next_in = const_cast<Bytef*>(idat[next_chunk].data);
        stream.avail_in = idat[next_chunk].size;
        ++next_chunk;
        continue;
      }
      const int r = inflate(&stream, Z_NO_FLUSH);
      if (r == Z_STREAM_END && stream.avail_out > 0) return false;
      if (r != Z_OK && r != Z_STREAM_END && r != Z_BUF_ERROR) return false;
    }
    if (!Unfilter(row[0], row + 1, prior + 1, n)) return false;
    const uint8_t* rgb = row + 1;
    uint8_t* out = bgr->ptr<uint8_t>(y);
    for (size_t i = 0; i < n; i += 3) {
      out[i] = rgb[i + 2];
      out[i + 1] = rgb[i + 1];
      out[i + 2] = rgb[i];
    }
    std::swap(row, prior);
  }
  // The stream's end, where zlib checks its Adler-32.
  uint8_t spare = 0;
  for (;;) {
    stream.next_out = &spare;
    stream.avail_out = 1;
    if (stream.avail_in == 0 && next_chunk < idat.size()) {
      stream.next_in = const_cast<Bytef*>(idat[next_chunk].data);
      stream.avail_in = idat[next_chunk].size;
      ++next_chunk;
    }
    const int r = inflate(&stream, Z_FINISH);
    if (r == Z_STREAM_END && stream.avail_out == 1) break;
    if (stream.avail_out == 0) return false;
    if (r != Z_BUF_ERROR || (stream.avail_in == 0 && next_chunk == idat.size())) {
      return false;
    }
  }
  return true;
}

}  // namespace corral::internal
