// Image files: PNG (8/16-bit, paletted, low bit depth), PGM/PPM (8/16-bit,
// either byte order on request) and PFM (little- or big-endian, bottom-up
// rows). Every reader throws InputError naming the file on bad bytes.
#pragma once

#include <opencv2/core.hpp>
#include <string>

namespace wheelsight::core {

// Reads an image as stored: CV_8U/CV_16U with 1 or 3 channels (BGR), or
// CV_32F for PFM. Refuses empty, truncated or absurdly large files.
cv::Mat ReadImage(const std::string& path);
// Reads a single-channel image; colour images are refused (not converted).
cv::Mat ReadGrayImage(const std::string& path);

// Reads a PFM (Pf = 1 channel, PF = 3), rows returned top-down.
cv::Mat ReadPfm(const std::string& path);
void WritePfm(const std::string& path, const cv::Mat& image);  // CV_32F, little-endian

// libfreenect/fakenect PGM: "P5 W H 65535" on one line, little-endian uint16.
cv::Mat ReadFakenectPgm(const std::string& path);
void WriteFakenectPgm(const std::string& path, const cv::Mat& raw16);

// Writes PNG via a temporary file and rename, so a reader never sees a
// half-written image. Throws InputError naming the file on failure.
void WriteImageAtomic(const std::string& path, const cv::Mat& image);

// Largest image edge any reader accepts (absurd sizes are refused, bounded memory).
inline constexpr int kMaxImageEdge = 16384;
// Largest image a simulated sensor renders (bounded memory for absurd options).
inline constexpr int kMaxImageEdgeForSensors = 8192;

}  // namespace wheelsight::core
