// Image files: PNG (8/16-bit, paletted, low bit depth), PGM/PPM (8/16-bit,
// either byte order on request) and PFM (little- or big-endian, bottom-up
// rows). Every reader throws InputError naming the file on bad bytes.
#pragma once

#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace wheelsight::core {

// Reads an image as stored: CV_8U/CV_16U with 1 or 3 channels (BGR), or
// CV_32F for PFM. Refuses empty, truncated or absurdly large files.
cv::Mat ReadImage(const std::string& path);
// Reads a single-channel image; colour images are refused (not converted).
cv::Mat ReadGrayImage(const std::string& path);

// Reads a PFM (Pf = 1 channel, PF = 3), rows returned top-down.
cv::Mat ReadPfm(const std::string& path);
void WritePfm(const std::string& path, const cv::Mat& image);  // CV_32F, little-endian
std::vector<unsigned char> EncodePfm(const cv::Mat& image);    // the file's bytes

// libfreenect/fakenect PGM: "P5 W H 65535" on one line, little-endian uint16.
cv::Mat ReadFakenectPgm(const std::string& path);
void WriteFakenectPgm(const std::string& path, const cv::Mat& raw16);

// PNG compression every writer uses unless told otherwise: the deflate level,
// 0 (stored) .. 9 (smallest), of core::EncodePng (png_encoder.h); -1 means
// this default. Level 1 is chosen by measurement (docs/run-and-report.md,
// "Stream writing"): against OpenCV's own PNG writer it takes about a fifth
// less CPU for a Kinect frame's images and writes about a fifth fewer bytes;
// higher levels cost far more time than they save bytes on noisy sensor
// images.
inline constexpr int kDefaultPngCompression = 1;

// The file bytes of `image` in the format of `path`'s extension (PNG unless
// .pfm), PNG at `png_compression` (above; EncodePng, or OpenCV for the
// types it does not take). Throws InputError naming `path` when the image
// cannot be encoded. Thread-safe.
std::vector<unsigned char> EncodeImage(const std::string& path, const cv::Mat& image,
                                       int png_compression = kDefaultPngCompression);
// Writes bytes via a temporary file and rename, so a reader never sees a
// half-written file. Throws InputError naming the file on failure (a full
// disk included); `path` then keeps its previous content or stays absent.
void WriteBytesAtomic(const std::string& path, const std::vector<unsigned char>& bytes);
// EncodeImage then WriteBytesAtomic.
void WriteImageAtomic(const std::string& path, const cv::Mat& image, int png_compression = kDefaultPngCompression);

// Largest image edge any reader accepts (absurd sizes are refused, bounded memory).
inline constexpr int kMaxImageEdge = 16384;
// Largest image a simulated sensor renders (bounded memory for absurd options).
inline constexpr int kMaxImageEdgeForSensors = 8192;

}  // namespace wheelsight::core
