// Stereo calibration (CALIB.yml, the cv::FileStorage YAML/XML subset read by
// live/opencv_storage_reader.h, not by OpenCV's own parser): the input
// is calib.yml (YAML, or XML when it starts with '<'). An accepted
// calibration must hold only finite numbers, and its rectification is
// computed (for image sizes up to 1280x1024, so the maps stay small; absurd
// accepted sizes are a separate finding, see docs/hardening.md). An accepted
// calibration written back with cv::FileStorage (writing only, no OpenCV
// parsing) must read back bit-identically.
#include <cmath>
#include <opencv2/core.hpp>

#include "fuzz/fuzz_util.h"
#include "live/stereo.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace wheelsight;
  const std::string path = fuzz::WriteInput("calib.yml", {reinterpret_cast<const char*>(data), size});
  return fuzz::RunAcceptingInputError([&] {
    const live::StereoCalibration calibration = live::ReadStereoCalibration(path);
    for (const cv::Mat* m : {&calibration.k1, &calibration.d1, &calibration.k2, &calibration.d2, &calibration.r,
                             &calibration.t}) {
      if (m->empty() || m->type() != CV_64F || !cv::checkRange(*m)) std::abort();
    }
    if (calibration.image_size.area() <= 1280 * 1024) {
      const live::StereoRectification rect = live::ComputeRectification(calibration);
      if (!(rect.baseline_m > 0) || !std::isfinite(rect.rectified.fx)) std::abort();
    }
    const std::string again = (fuzz::WorkDir() / "again.yml").string();
    {
      cv::FileStorage fs(again, cv::FileStorage::WRITE);
      fs << "image_size" << calibration.image_size << "K1" << calibration.k1 << "D1" << calibration.d1 << "K2"
         << calibration.k2 << "D2" << calibration.d2 << "R" << calibration.r << "T" << calibration.t;
    }
    live::StereoCalibration reread;
    try {
      reread = live::ReadStereoCalibration(again);
    } catch (const core::InputError& e) {  // refusing our own write-back is a finding, not a refusal
      std::fprintf(stderr, "write-back refused: %s\n", e.what());
      std::abort();
    }
    if (reread.image_size != calibration.image_size) std::abort();
    for (const auto& [a, b] : {std::pair{&calibration.k1, &reread.k1}, {&calibration.d1, &reread.d1},
                               {&calibration.k2, &reread.k2}, {&calibration.d2, &reread.d2},
                               {&calibration.r, &reread.r}, {&calibration.t, &reread.t}}) {
      if (a->size() != b->size() || cv::norm(*a, *b, cv::NORM_INF) != 0.0) std::abort();
    }
  });
}
