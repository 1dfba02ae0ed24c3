// sequence.json: the input is the manifest of a sequence folder that holds
// 4x3 frames for the seeds' timestamps (0.000000, 0.100000, 1.500000) in
// every stream folder: 16-bit for depth/depth_registered/disparity/raw/ir,
// 8-bit colour for rgb, 8-bit grey for left/right. Accepted manifests have
// their first and last frame read (a missing or mis-sized frame must be
// refused as such).
#include <filesystem>
#include <opencv2/core.hpp>

#include "core/image_io.h"
#include "core/sequence.h"
#include "fuzz/fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace wheelsight;
  static const bool frames_written = [] {
    const cv::Mat depth(3, 4, CV_16UC1, cv::Scalar(5000)), rgb(3, 4, CV_8UC3, cv::Scalar(1, 2, 3)),
        gray(3, 4, CV_8UC1, cv::Scalar(7));
    for (const char* stream : {"depth", "depth_registered", "disparity", "raw", "ir", "rgb", "left", "right"}) {
      const std::string name(stream);
      const cv::Mat& image = name == "rgb" ? rgb : (name == "left" || name == "right") ? gray : depth;
      std::filesystem::create_directories(fuzz::WorkDir() / "seq" / name);
      for (const char* ts : {"0.000000", "0.100000", "1.500000"}) {
        core::WriteImageAtomic((fuzz::WorkDir() / "seq" / name / (std::string(ts) + ".png")).string(), image);
      }
    }
    return true;
  }();
  (void)frames_written;
  fuzz::WriteInput("seq/sequence.json", {reinterpret_cast<const char*>(data), size});
  return fuzz::RunAcceptingInputError([&] {
    const core::SequenceReader reader((fuzz::WorkDir() / "seq").string());
    if (reader.size() > 0) {
      (void)reader.GroundTruthPose(0);
      (void)reader.GroundTruthDir(reader.size() - 1);
      try {
        (void)reader.ReadFrame(0);
      } catch (const core::InputError&) {
      }
      (void)reader.ReadFrame(reader.size() - 1);
    }
  });
}
