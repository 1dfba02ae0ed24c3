#include "core/image_io.h"

#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <vector>

#include "core/check.h"
#include "core/png_encoder.h"

namespace wheelsight::core {
namespace {

std::vector<unsigned char> ReadFileBytes(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) ThrowInputError(path, "no such file");
  std::ifstream in(path, std::ios::binary);
  if (!in) ThrowInputError(path, "cannot open for reading");
  std::vector<unsigned char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (bytes.empty()) ThrowInputError(path, "empty file");
  return bytes;
}

// Netpbm header token reader that skips whitespace and '#' comments.
class HeaderReader {
 public:
  HeaderReader(const std::vector<unsigned char>& bytes, const std::string& path) : bytes_(bytes), path_(path) {}
  std::string Token() {
    SkipSpaceAndComments();
    std::string token;
    while (pos_ < bytes_.size() && !std::isspace(bytes_[pos_])) token.push_back(static_cast<char>(bytes_[pos_++]));
    if (token.empty()) ThrowInputError(path_, "truncated header");
    return token;
  }
  long Integer(const char* what) {
    const std::string token = Token();
    char* end = nullptr;
    const long value = std::strtol(token.c_str(), &end, 10);
    if (*end != '\0') ThrowInputError(path_, std::string("header field ") + what + " is not an integer");
    return value;
  }
  // The single whitespace byte that ends the header.
  size_t DataStart() {
    if (pos_ >= bytes_.size()) ThrowInputError(path_, "truncated header");
    return pos_ + 1;
  }

 private:
  void SkipSpaceAndComments() {
    while (pos_ < bytes_.size()) {
      if (std::isspace(bytes_[pos_])) {
        ++pos_;
      } else if (bytes_[pos_] == '#') {
        while (pos_ < bytes_.size() && bytes_[pos_] != '\n') ++pos_;
      } else {
        break;
      }
    }
  }
  const std::vector<unsigned char>& bytes_;
  const std::string& path_;
  size_t pos_ = 0;
};

void CheckSize(long width, long height, const std::string& path) {
  if (width <= 0 || height <= 0 || width > kMaxImageEdge || height > kMaxImageEdge) {
    ThrowInputError(path, "image size " + std::to_string(width) + "x" + std::to_string(height) +
                              " is outside 1.." + std::to_string(kMaxImageEdge));
  }
}

// Binary PGM/PPM (P5/P6), 8 or 16 bit; 16-bit samples big-endian per the
// Netpbm spec unless little_endian.
cv::Mat ReadNetpbm(const std::vector<unsigned char>& bytes, const std::string& path, bool little_endian) {
  HeaderReader header(bytes, path);
  const std::string magic = header.Token();
  if (magic != "P5" && magic != "P6") ThrowInputError(path, "not a binary PGM/PPM (magic '" + magic + "')");
  const int channels = magic == "P5" ? 1 : 3;
  const long width = header.Integer("width");
  const long height = header.Integer("height");
  CheckSize(width, height, path);
  const long max_value = header.Integer("maxval");
  if (max_value <= 0 || max_value > 65535) ThrowInputError(path, "maxval must be 1..65535");
  const size_t start = header.DataStart();
  const int bytes_per_sample = max_value > 255 ? 2 : 1;
  const size_t needed = static_cast<size_t>(width) * height * channels * bytes_per_sample;
  if (bytes.size() < start + needed) {
    ThrowInputError(path, "truncated: " + std::to_string(bytes.size() - std::min(bytes.size(), start)) +
                              " data bytes, need " + std::to_string(needed));
  }
  cv::Mat image(static_cast<int>(height), static_cast<int>(width),
                CV_MAKETYPE(bytes_per_sample == 2 ? CV_16U : CV_8U, channels));
  const unsigned char* src = bytes.data() + start;
  if (bytes_per_sample == 1) {
    std::memcpy(image.data, src, needed);
  } else {
    uint16_t* dst = image.ptr<uint16_t>();
    const size_t count = needed / 2;
    for (size_t i = 0; i < count; ++i) {
      dst[i] = little_endian ? static_cast<uint16_t>(src[2 * i] | (src[2 * i + 1] << 8))
                             : static_cast<uint16_t>((src[2 * i] << 8) | src[2 * i + 1]);
    }
  }
  if (channels == 3) cv::cvtColor(image, image, cv::COLOR_RGB2BGR);
  return image;
}

bool EndsWith(const std::string& s, const std::string& suffix) {
  if (s.size() < suffix.size()) return false;
  std::string tail = s.substr(s.size() - suffix.size());
  for (char& c : tail) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return tail == suffix;
}

}  // namespace

cv::Mat ReadPfm(const std::string& path) {
  const std::vector<unsigned char> bytes = ReadFileBytes(path);
  HeaderReader header(bytes, path);
  const std::string magic = header.Token();
  if (magic != "Pf" && magic != "PF") ThrowInputError(path, "not a PFM (magic '" + magic + "')");
  const int channels = magic == "Pf" ? 1 : 3;
  const long width = header.Integer("width");
  const long height = header.Integer("height");
  CheckSize(width, height, path);
  const std::string scale_token = header.Token();
  char* end = nullptr;
  const double scale = std::strtod(scale_token.c_str(), &end);
  if (*end != '\0' || !std::isfinite(scale) || scale == 0.0) ThrowInputError(path, "bad PFM scale '" + scale_token + "'");
  const bool little_endian = scale < 0;
  const size_t start = header.DataStart();
  const size_t needed = static_cast<size_t>(width) * height * channels * 4;
  if (bytes.size() < start + needed) ThrowInputError(path, "truncated PFM data");
  cv::Mat image(static_cast<int>(height), static_cast<int>(width), CV_MAKETYPE(CV_32F, channels));
  const size_t row_bytes = static_cast<size_t>(width) * channels * 4;
  for (long row = 0; row < height; ++row) {
    // PFM rows run bottom-up.
    const unsigned char* src = bytes.data() + start + row_bytes * (height - 1 - row);
    unsigned char* dst = image.ptr<unsigned char>(static_cast<int>(row));
    for (size_t i = 0; i < row_bytes; i += 4) {
      if (little_endian) {
        dst[i] = src[i]; dst[i + 1] = src[i + 1]; dst[i + 2] = src[i + 2]; dst[i + 3] = src[i + 3];
      } else {
        dst[i] = src[i + 3]; dst[i + 1] = src[i + 2]; dst[i + 2] = src[i + 1]; dst[i + 3] = src[i];
      }
    }
  }
  if (channels == 3) cv::cvtColor(image, image, cv::COLOR_RGB2BGR);
  return image;
}

std::vector<unsigned char> EncodePfm(const cv::Mat& image) {
  WS_CHECK(image.depth() == CV_32F && (image.channels() == 1 || image.channels() == 3), "EncodePfm needs CV_32F");
  cv::Mat rgb = image;
  if (image.channels() == 3) cv::cvtColor(image, rgb, cv::COLOR_BGR2RGB);
  const std::string header = std::string(image.channels() == 1 ? "Pf" : "PF") + "\n" + std::to_string(image.cols) +
                             " " + std::to_string(image.rows) + "\n-1\n";
  const size_t row_bytes = static_cast<size_t>(rgb.cols) * rgb.elemSize();
  std::vector<unsigned char> bytes(header.begin(), header.end());
  bytes.reserve(header.size() + row_bytes * rgb.rows);
  for (int row = image.rows - 1; row >= 0; --row) {  // bottom-up
    bytes.insert(bytes.end(), rgb.ptr(row), rgb.ptr(row) + row_bytes);
  }
  return bytes;
}

void WritePfm(const std::string& path, const cv::Mat& image) { WriteBytesAtomic(path, EncodePfm(image)); }

cv::Mat ReadFakenectPgm(const std::string& path) {
  const cv::Mat image = ReadNetpbm(ReadFileBytes(path), path, /*little_endian=*/true);
  if (image.type() != CV_16UC1) ThrowInputError(path, "expected a 16-bit single-channel PGM");
  return image;
}

void WriteFakenectPgm(const std::string& path, const cv::Mat& raw16) {
  WS_CHECK(raw16.type() == CV_16UC1, "WriteFakenectPgm needs CV_16UC1");
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary);
    if (!out) ThrowInputError(path, "cannot open for writing");
    // libfreenect's fakenect header: a single line, then little-endian samples.
    out << "P5 " << raw16.cols << " " << raw16.rows << " 65535\n";
    std::vector<unsigned char> row_bytes(static_cast<size_t>(raw16.cols) * 2);
    for (int row = 0; row < raw16.rows; ++row) {
      const uint16_t* src = raw16.ptr<uint16_t>(row);
      for (int col = 0; col < raw16.cols; ++col) {
        row_bytes[2 * col] = static_cast<unsigned char>(src[col] & 0xff);
        row_bytes[2 * col + 1] = static_cast<unsigned char>(src[col] >> 8);
      }
      out.write(reinterpret_cast<const char*>(row_bytes.data()), static_cast<std::streamsize>(row_bytes.size()));
    }
    if (!out) ThrowInputError(path, "write failed");
  }
  std::filesystem::rename(tmp, path);
}

cv::Mat ReadImage(const std::string& path) {
  if (EndsWith(path, ".pfm")) return ReadPfm(path);
  const std::vector<unsigned char> bytes = ReadFileBytes(path);
  if (bytes.size() >= 2 && bytes[0] == 'P' && (bytes[1] == '5' || bytes[1] == '6')) {
    return ReadNetpbm(bytes, path, /*little_endian=*/false);
  }
  if (bytes.size() >= 2 && bytes[0] == 'P' && (bytes[1] == 'f' || bytes[1] == 'F')) return ReadPfm(path);
  // PNG (paletted and low bit depth expand to 8 bit), JPEG, ... through OpenCV.
  // Check the declared size first so an absurd header cannot allocate.
  if (bytes.size() >= 24 && std::memcmp(bytes.data(), "\x89PNG\r\n\x1a\n", 8) == 0) {
    const long width = (long(bytes[16]) << 24) | (bytes[17] << 16) | (bytes[18] << 8) | bytes[19];
    const long height = (long(bytes[20]) << 24) | (bytes[21] << 16) | (bytes[22] << 8) | bytes[23];
    CheckSize(width, height, path);
  }
  cv::Mat image;
  try {
    image = cv::imdecode(bytes, cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception&) {
    image.release();
  }
  if (image.empty()) ThrowInputError(path, "not a readable image (corrupt or unsupported format)");
  CheckSize(image.cols, image.rows, path);
  if (image.channels() == 4) cv::cvtColor(image, image, cv::COLOR_BGRA2BGR);
  return image;
}

cv::Mat ReadGrayImage(const std::string& path) {
  cv::Mat image = ReadImage(path);
  if (image.channels() != 1) {
    // Paletted PNGs decode to BGR; accept them when every pixel is grey.
    std::vector<cv::Mat> planes;
    cv::split(image, planes);
    if (cv::countNonZero(planes[0] != planes[1]) == 0 && cv::countNonZero(planes[1] != planes[2]) == 0) {
      return planes[0];
    }
    ThrowInputError(path, "expected a single-channel image, found " + std::to_string(image.channels()) + " channels");
  }
  return image;
}

std::vector<unsigned char> EncodeImage(const std::string& path, const cv::Mat& image, int png_compression) {
  WS_CHECK(!image.empty(), "EncodeImage of an empty image: " << path);
  WS_CHECK(png_compression >= -1 && png_compression <= 9, "png_compression " << png_compression);
  if (EndsWith(path, ".pfm")) return EncodePfm(image);
  std::string extension = std::filesystem::path(path).extension().string();
  if (extension.empty()) extension = ".png";
  const int level = png_compression < 0 ? kDefaultPngCompression : png_compression;
  if (extension == ".png" && PngEncoderSupports(image)) return EncodePng(image, level);
  std::vector<unsigned char> encoded;
  bool ok = false;
  try {
    std::vector<int> params;
    if (extension == ".png") params = {cv::IMWRITE_PNG_COMPRESSION, level};
    ok = cv::imencode(extension, image, encoded, params);
  } catch (const cv::Exception&) {
    ok = false;
  }
  if (!ok) ThrowInputError(path, "cannot encode image");
  return encoded;
}

void WriteBytesAtomic(const std::string& path, const std::vector<unsigned char>& bytes) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary);
    if (!out) ThrowInputError(path, "cannot open for writing");
    out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
    out.close();
    if (!out) {
      std::error_code ignored;
      std::filesystem::remove(tmp, ignored);
      ThrowInputError(path, "write failed (disk full?)");
    }
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) ThrowInputError(path, "cannot rename into place: " + ec.message());
}

void WriteImageAtomic(const std::string& path, const cv::Mat& image, int png_compression) {
  WriteBytesAtomic(path, EncodeImage(path, image, png_compression));
}

}  // namespace wheelsight::core
