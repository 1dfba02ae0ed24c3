// TUM RGB-D lists: parts 0..3 are depth.txt, rgb.txt, groundtruth.txt and
// accelerometer.txt of a plain TUM folder (no sequence.json). The folder
// also holds one valid 4x3 depth PNG, depth/1.png, and one valid colour PNG,
// rgb/1.png, so lists naming them get past the file checks.
#include <filesystem>
#include <opencv2/core.hpp>

#include "core/image_io.h"
#include "core/sequence.h"
#include "fuzz/fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace wheelsight;
  static const bool images_written = [] {
    std::filesystem::create_directories(fuzz::WorkDir() / "tum/depth");
    std::filesystem::create_directories(fuzz::WorkDir() / "tum/rgb");
    core::WriteImageAtomic((fuzz::WorkDir() / "tum/depth/1.png").string(), cv::Mat(3, 4, CV_16UC1, cv::Scalar(5000)));
    core::WriteImageAtomic((fuzz::WorkDir() / "tum/rgb/1.png").string(), cv::Mat(3, 4, CV_8UC3, cv::Scalar(1, 2, 3)));
    return true;
  }();
  (void)images_written;
  const auto parts = fuzz::SplitParts(data, size, 4);
  fuzz::WriteParts(parts, {"tum/depth.txt", "tum/rgb.txt", "tum/groundtruth.txt", "tum/accelerometer.txt"});
  return fuzz::RunAcceptingInputError([&] {
    const core::SequenceReader reader((fuzz::WorkDir() / "tum").string());
    for (int i : {0, reader.size() - 1}) {
      if (i < 0) continue;
      (void)reader.GroundTruthPose(i);
      try {
        const core::Frame frame = reader.ReadFrame(i);
        if (frame.depth_m.empty()) std::abort();  // a TUM frame read without error has depth
      } catch (const core::InputError&) {
      }
    }
  });
}
