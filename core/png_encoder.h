// A PNG encoder for the images sequences store (8/16-bit, 1, 3 or 4
// channels), built on libdeflate rather than libpng + zlib: at the same
// compression level it is about 1.6 times as fast on 16-bit depth images and writes
// smaller files, since zlib's RLE strategy (OpenCV's default) finds no
// repeats in smooth 16-bit depth. The files are ordinary PNG (ISO/IEC
// 15948): one IHDR, one IDAT, IEND, no interlace, one filter type for every
// row. Any decoder reads them back to the exact pixels.
#pragma once

#include <opencv2/core.hpp>
#include <vector>

namespace wheelsight::core {

// True when EncodePng takes `image` (CV_8U or CV_16U, 1, 3 or 4 channels, in
// OpenCV's BGR(A) order); other images go through OpenCV.
bool PngEncoderSupports(const cv::Mat& image);

// PNG file bytes of `image` at deflate `level` 0 (stored) .. 12 (smallest;
// libdeflate's scale, 1..9 comparable to zlib's). Rows are filtered with
// None for grey images (raw differences of depth and labels compress worse
// than the values) and Sub for colour. Thread-safe.
std::vector<unsigned char> EncodePng(const cv::Mat& image, int level);

}  // namespace wheelsight::core
