// EncodePng writes standard PNG: OpenCV's libpng decoder must read every
// supported type back to the exact pixels, at every level, and the chunk
// structure must be the one the PNG specification fixes.
#include "core/png_encoder.h"

#include <gtest/gtest.h>

#include <cstring>
#include <opencv2/imgcodecs.hpp>
#include <string>

#include "core/image_io.h"

namespace wheelsight::core {
namespace {

// Noise over a smooth ramp, so that both filters and the matcher get work.
cv::Mat TestImage(int type, int rows, int cols, uint32_t seed) {
  cv::Mat image(rows, cols, type);
  cv::RNG rng(seed);
  const int max = CV_MAT_DEPTH(type) == CV_16U ? 65535 : 255;
  rng.fill(image, cv::RNG::UNIFORM, 0, max + 1);
  cv::Mat ramp(rows, cols, type);
  for (int y = 0; y < rows; ++y) {
    for (int x = 0; x < cols * image.channels(); ++x) {
      const int v = (x * 37 + y * 11) % (max + 1);
      if (CV_MAT_DEPTH(type) == CV_16U) ramp.ptr<uint16_t>(y)[x] = static_cast<uint16_t>(v);
      else ramp.ptr<uint8_t>(y)[x] = static_cast<uint8_t>(v);
    }
  }
  cv::Mat half(rows, cols, CV_8U);
  rng.fill(half, cv::RNG::UNIFORM, 0, 2);
  ramp.copyTo(image, half);  // half the pixels smooth, half noise
  return image;
}

bool SamePixels(const cv::Mat& a, const cv::Mat& b) {
  if (a.type() != b.type() || a.size() != b.size()) return false;
  for (int y = 0; y < a.rows; ++y) {
    if (std::memcmp(a.ptr(y), b.ptr(y), a.cols * a.elemSize()) != 0) return false;
  }
  return true;
}

TEST(PngEncoder, EveryTypeAndLevelDecodesToTheSamePixels) {
  for (int type : {CV_8UC1, CV_8UC3, CV_8UC4, CV_16UC1, CV_16UC3, CV_16UC4}) {
    for (int level : {0, 1, 6, 9, 12}) {
      const cv::Mat image = TestImage(type, 37, 53, static_cast<uint32_t>(type * 13 + level));
      const std::vector<unsigned char> png = EncodePng(image, level);
      const cv::Mat decoded = cv::imdecode(png, cv::IMREAD_UNCHANGED);
      EXPECT_TRUE(SamePixels(image, decoded)) << "type " << type << " level " << level;
    }
  }
}

TEST(PngEncoder, OneByOneAndOddSizesAndViews) {
  const cv::Mat one(1, 1, CV_16UC1, cv::Scalar(54321));
  EXPECT_TRUE(SamePixels(one, cv::imdecode(EncodePng(one, 1), cv::IMREAD_UNCHANGED)));
  const cv::Mat big = TestImage(CV_8UC3, 64, 64, 7);
  const cv::Mat view = big(cv::Rect(3, 5, 17, 29));  // not continuous: rows have a stride
  ASSERT_FALSE(view.isContinuous());
  EXPECT_TRUE(SamePixels(view, cv::imdecode(EncodePng(view, 1), cv::IMREAD_UNCHANGED)));
}

TEST(PngEncoder, ChunkLayoutIsSignatureIhdrIdatIend) {
  const cv::Mat image = TestImage(CV_16UC1, 10, 20, 3);
  const std::vector<unsigned char> png = EncodePng(image, 1);
  ASSERT_GT(png.size(), 8u + 25u + 12u + 12u);
  EXPECT_EQ(std::memcmp(png.data(), "\x89PNG\r\n\x1a\n", 8), 0);
  EXPECT_EQ(std::string(png.begin() + 12, png.begin() + 16), "IHDR");
  EXPECT_EQ(png[8 + 8 + 8], 16);  // bit depth
  EXPECT_EQ(png[8 + 8 + 9], 0);   // greyscale
  EXPECT_EQ(std::string(png.begin() + 37, png.begin() + 41), "IDAT");
  EXPECT_EQ(std::string(png.end() - 8, png.end() - 4), "IEND");
}

TEST(PngEncoder, HigherLevelsAreNoLargerAndStoredIsUncompressed) {
  cv::Mat depth(120, 160, CV_16UC1);
  for (int y = 0; y < depth.rows; ++y) {
    for (int x = 0; x < depth.cols; ++x) depth.at<uint16_t>(y, x) = static_cast<uint16_t>(5000 + 20 * y + (x % 7));
  }
  const size_t stored = EncodePng(depth, 0).size();
  const size_t fast = EncodePng(depth, 1).size();
  const size_t small = EncodePng(depth, 9).size();
  EXPECT_GE(stored, depth.total() * 2);
  EXPECT_LT(fast, stored / 4);
  EXPECT_LE(small, fast);
}

TEST(PngEncoder, UnsupportedTypesAreRefusedAndEncodeImageFallsBackToOpenCv) {
  const cv::Mat floats(4, 4, CV_32F, cv::Scalar(1.5f));
  EXPECT_FALSE(PngEncoderSupports(floats));
  EXPECT_FALSE(PngEncoderSupports(cv::Mat()));
  EXPECT_FALSE(PngEncoderSupports(cv::Mat(4, 4, CV_8UC2)));
  EXPECT_TRUE(PngEncoderSupports(cv::Mat(4, 4, CV_16UC1)));
  // EncodeImage takes the encoder for what it supports, at every level,
  // and -1 as the default level.
  const cv::Mat image = TestImage(CV_8UC1, 9, 9, 1);
  EXPECT_EQ(EncodeImage("a.png", image, -1), EncodeImage("a.png", image, kDefaultPngCompression));
  EXPECT_EQ(EncodeImage("a.png", image, 4), EncodePng(image, 4));
}

}  // namespace
}  // namespace wheelsight::core
