// Image frames: byte 0 picks the file name's extension (.png, .pgm, .ppm,
// .pfm), the rest is the file. ReadImage, then ReadGrayImage; an accepted
// image must respect the documented size bound.
#include "core/image_io.h"
#include "fuzz/fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace wheelsight;
  if (size < 1) return 0;
  static const char* const kNames[] = {"frame.png", "frame.pgm", "frame.ppm", "frame.pfm"};
  const std::string path = fuzz::WriteInput(kNames[data[0] % 4], {reinterpret_cast<const char*>(data + 1), size - 1});
  fuzz::RunAcceptingInputError([&] {
    const cv::Mat image = core::ReadImage(path);
    if (image.empty() || image.cols > core::kMaxImageEdge || image.rows > core::kMaxImageEdge) std::abort();
  });
  fuzz::RunAcceptingInputError([&] {
    const cv::Mat gray = core::ReadGrayImage(path);
    if (gray.channels() != 1) std::abort();
  });
  return 0;
}
