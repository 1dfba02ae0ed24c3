#include "core/image_io.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>

#include "core/check.h"

namespace wheelsight::core {
namespace {
namespace fs = std::filesystem;

class ImageIo : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("ws_image_io_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string Path(const std::string& name) const { return (dir_ / name).string(); }
  void WriteBytes(const std::string& name, const std::string& bytes) const {
    std::ofstream(Path(name), std::ios::binary) << bytes;
  }
  fs::path dir_;
};

TEST_F(ImageIo, PfmRoundTripIsExactAndTopDown) {
  cv::Mat image(3, 4, CV_32F);
  for (int v = 0; v < 3; ++v)
    for (int u = 0; u < 4; ++u) image.at<float>(v, u) = v * 10.0f + u + 0.25f;
  image.at<float>(0, 0) = std::numeric_limits<float>::infinity();  // "unknown" in Middlebury's PFMs
  WritePfm(Path("a.pfm"), image);
  const cv::Mat back = ReadImage(Path("a.pfm"));
  ASSERT_EQ(back.type(), CV_32F);
  EXPECT_TRUE(std::isinf(back.at<float>(0, 0)));
  EXPECT_EQ(back.at<float>(2, 3), 23.25f);
  EXPECT_EQ(back.at<float>(1, 0), 10.25f);
}

TEST_F(ImageIo, BigEndianPfmIsRead) {
  // 1x2 image, scale +1 (big-endian), one row: 1.0f, 2.0f.
  std::string bytes = "Pf\n2 1\n1.0\n";
  const unsigned char one[4] = {0x3f, 0x80, 0, 0}, two[4] = {0x40, 0, 0, 0};
  bytes.append(reinterpret_cast<const char*>(one), 4).append(reinterpret_cast<const char*>(two), 4);
  WriteBytes("be.pfm", bytes);
  const cv::Mat image = ReadPfm(Path("be.pfm"));
  EXPECT_EQ(image.at<float>(0, 0), 1.0f);
  EXPECT_EQ(image.at<float>(0, 1), 2.0f);
}

TEST_F(ImageIo, FakenectPgmRoundTripIsLittleEndianWithOneLineHeader) {
  cv::Mat raw(2, 3, CV_16U);
  raw.at<uint16_t>(0, 0) = 2047;
  raw.at<uint16_t>(1, 2) = 0x0102;
  WriteFakenectPgm(Path("d.pgm"), raw);
  std::ifstream in(Path("d.pgm"), std::ios::binary);
  std::string header;
  std::getline(in, header);
  EXPECT_EQ(header, "P5 3 2 65535");
  const cv::Mat back = ReadFakenectPgm(Path("d.pgm"));
  EXPECT_EQ(cv::countNonZero(back != raw), 0);
}

TEST_F(ImageIo, SixteenBitPngAndNetpbmAreReadAsStored) {
  cv::Mat depth(4, 5, CV_16U, cv::Scalar(12345));
  ASSERT_TRUE(cv::imwrite(Path("d.png"), depth));
  const cv::Mat png = ReadImage(Path("d.png"));
  EXPECT_EQ(png.type(), CV_16UC1);
  EXPECT_EQ(png.at<uint16_t>(3, 4), 12345);
  // Standard Netpbm 16-bit is big-endian.
  std::string pgm = "P5\n# comment\n1 1\n65535\n";
  pgm.push_back(0x01);
  pgm.push_back(0x02);
  WriteBytes("b.pgm", pgm);
  EXPECT_EQ(ReadImage(Path("b.pgm")).at<uint16_t>(0, 0), 0x0102);
}

TEST_F(ImageIo, BadFilesAreRefusedNamingTheFile) {
  auto expect_error = [&](const std::string& name, const std::string& fragment) {
    try {
      ReadImage(Path(name));
      ADD_FAILURE() << name << " was accepted";
    } catch (const InputError& e) {
      const std::string message = e.what();
      EXPECT_NE(message.find(name), std::string::npos) << message;
      EXPECT_NE(message.find(fragment), std::string::npos) << message;
      EXPECT_EQ(message.find('\n'), std::string::npos) << "one line: " << message;
    }
  };
  expect_error("missing.png", "no such file");
  WriteBytes("empty.png", "");
  expect_error("empty.png", "empty file");
  WriteBytes("garbage.png", "this is not an image at all");
  expect_error("garbage.png", "not a readable image");
  WriteBytes("trunc.pgm", "P5 640 480 255\nabc");
  expect_error("trunc.pgm", "truncated");
  WriteBytes("huge.pgm", "P5 100000 100000 255\n");
  expect_error("huge.pgm", "outside");
  WriteBytes("trunc.pfm", "Pf\n10 10\n-1\n1234");
  expect_error("trunc.pfm", "truncated");
  // A PNG whose header claims an absurd size is refused before decoding.
  std::string png("\x89PNG\r\n\x1a\n\0\0\0\x0dIHDR\x7f\xff\xff\xff\x7f\xff\xff\xff", 24);
  WriteBytes("absurd.png", png);
  expect_error("absurd.png", "outside");
}

TEST_F(ImageIo, ColourImageIsRefusedWhereGreyIsNeeded) {
  cv::Mat colour(2, 2, CV_8UC3, cv::Scalar(1, 2, 3));
  ASSERT_TRUE(cv::imwrite(Path("c.png"), colour));
  EXPECT_THROW(ReadGrayImage(Path("c.png")), InputError);
  cv::Mat grey_as_colour(2, 2, CV_8UC3, cv::Scalar(9, 9, 9));
  ASSERT_TRUE(cv::imwrite(Path("g.png"), grey_as_colour));
  EXPECT_EQ(ReadGrayImage(Path("g.png")).at<uint8_t>(1, 1), 9);
}

TEST_F(ImageIo, AtomicWriteLeavesNoTemporary) {
  WriteImageAtomic(Path("x.png"), cv::Mat(2, 2, CV_8U, cv::Scalar(5)));
  EXPECT_TRUE(fs::exists(Path("x.png")));
  EXPECT_FALSE(fs::exists(Path("x.png.tmp")));
}

}  // namespace
}  // namespace wheelsight::core
