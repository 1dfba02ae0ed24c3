#include "core/png_encoder.h"

#include <libdeflate.h>

#include <array>
#include <cstring>
#include <memory>

#include "core/check.h"

namespace wheelsight::core {
namespace {

constexpr unsigned char kSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
constexpr int kMaxLevel = 12;  // libdeflate's range

void PutU32(uint32_t v, unsigned char* out) {
  out[0] = static_cast<unsigned char>(v >> 24);
  out[1] = static_cast<unsigned char>(v >> 16);
  out[2] = static_cast<unsigned char>(v >> 8);
  out[3] = static_cast<unsigned char>(v);
}

// Appends one chunk: length, type, data, CRC-32 of type and data (PNG 5.3).
void AppendChunk(const char type[4], const unsigned char* data, size_t size, std::vector<unsigned char>* png) {
  WS_CHECK(size <= 0x7fffffffu, "PNG chunk of " << size << " bytes");
  unsigned char word[4];
  PutU32(static_cast<uint32_t>(size), word);
  png->insert(png->end(), word, word + 4);
  const size_t start = png->size();
  png->insert(png->end(), type, type + 4);
  if (size > 0) png->insert(png->end(), data, data + size);
  PutU32(libdeflate_crc32(0, png->data() + start, size + 4), word);
  png->insert(png->end(), word, word + 4);
}

// One compressor per thread and level: allocation is costly at high levels
// and a compressor is not safe to share between threads.
libdeflate_compressor* Compressor(int level) {
  struct Free {
    void operator()(libdeflate_compressor* c) const { libdeflate_free_compressor(c); }
  };
  thread_local std::array<std::unique_ptr<libdeflate_compressor, Free>, kMaxLevel + 1> compressors;
  auto& c = compressors[level];
  if (!c) c.reset(libdeflate_alloc_compressor(level));
  WS_CHECK(c != nullptr, "libdeflate_alloc_compressor(" << level << ") failed");
  return c.get();
}

// Row `y` in PNG sample order (RGB(A), big-endian 16-bit) into `out`.
void PngRow(const cv::Mat& image, int y, unsigned char* out) {
  const int channels = image.channels();
  const int cols = image.cols;
  if (image.depth() == CV_8U) {
    const unsigned char* in = image.ptr<unsigned char>(y);
    if (channels == 1) {
      std::memcpy(out, in, cols);
      return;
    }
    for (int x = 0; x < cols; ++x, in += channels, out += channels) {
      out[0] = in[2], out[1] = in[1], out[2] = in[0];
      if (channels == 4) out[3] = in[3];
    }
    return;
  }
  const uint16_t* in = image.ptr<uint16_t>(y);
  const int order[4] = {channels == 1 ? 0 : 2, 1, 0, 3};  // BGR(A) -> RGB(A)
  for (int x = 0; x < cols; ++x, in += channels) {
    for (int c = 0; c < channels; ++c, out += 2) {
      const uint16_t v = in[order[c]];
      out[0] = static_cast<unsigned char>(v >> 8);
      out[1] = static_cast<unsigned char>(v);
    }
  }
}

}  // namespace

bool PngEncoderSupports(const cv::Mat& image) {
  const int channels = image.channels();
  return !image.empty() && image.dims == 2 && (image.depth() == CV_8U || image.depth() == CV_16U) &&
         (channels == 1 || channels == 3 || channels == 4);
}

std::vector<unsigned char> EncodePng(const cv::Mat& image, int level) {
  WS_CHECK(PngEncoderSupports(image), "EncodePng of a " << image.cols << "x" << image.rows << " image of type "
                                                        << image.type());
  WS_CHECK(level >= 0 && level <= kMaxLevel, "PNG deflate level " << level);
  const int channels = image.channels();
  const int bytes_per_sample = image.depth() == CV_16U ? 2 : 1;
  const size_t pixel_bytes = static_cast<size_t>(channels) * bytes_per_sample;
  const size_t row_bytes = pixel_bytes * image.cols;
  const unsigned char filter = channels == 1 ? 0 : 1;  // None, Sub (PNG 9.2)

  // The filtered scanlines: a filter-type byte, then the row.
  std::vector<unsigned char> scanlines((row_bytes + 1) * image.rows);
  std::vector<unsigned char> row(row_bytes);
  for (int y = 0; y < image.rows; ++y) {
    unsigned char* out = scanlines.data() + (row_bytes + 1) * y;
    out[0] = filter;
    if (filter == 0) {
      PngRow(image, y, out + 1);
      continue;
    }
    PngRow(image, y, row.data());
    std::memcpy(out + 1, row.data(), pixel_bytes);
    for (size_t i = pixel_bytes; i < row_bytes; ++i) {
      out[1 + i] = static_cast<unsigned char>(row[i] - row[i - pixel_bytes]);
    }
  }

  libdeflate_compressor* compressor = Compressor(level);
  std::vector<unsigned char> idat(libdeflate_zlib_compress_bound(compressor, scanlines.size()));
  const size_t idat_size =
      libdeflate_zlib_compress(compressor, scanlines.data(), scanlines.size(), idat.data(), idat.size());
  WS_CHECK(idat_size > 0, "libdeflate_zlib_compress of " << scanlines.size() << " bytes failed");

  unsigned char header[13];
  PutU32(static_cast<uint32_t>(image.cols), header);
  PutU32(static_cast<uint32_t>(image.rows), header + 4);
  header[8] = static_cast<unsigned char>(8 * bytes_per_sample);               // bit depth
  header[9] = static_cast<unsigned char>(channels == 1 ? 0 : channels == 3 ? 2 : 6);  // grey, RGB, RGBA
  header[10] = header[11] = header[12] = 0;  // deflate, adaptive filtering, no interlace
  std::vector<unsigned char> png;
  png.reserve(sizeof(kSignature) + 3 * 12 + sizeof(header) + idat_size);
  png.insert(png.end(), kSignature, kSignature + sizeof(kSignature));
  AppendChunk("IHDR", header, sizeof(header), &png);
  AppendChunk("IDAT", idat.data(), idat_size, &png);
  AppendChunk("IEND", nullptr, 0, &png);
  return png;
}

}  // namespace wheelsight::core
