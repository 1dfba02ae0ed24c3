// Stereo calibration (CALIB.yml, cv::FileStorage YAML): the input is
// calib.yml. An accepted calibration must hold only finite numbers, and
// its rectification is computed (for image sizes up to 1280x1024, so the
// maps stay small; absurd accepted sizes are a separate finding, see
// docs/hardening.md).
#include <cmath>
#include <opencv2/core.hpp>

#include "fuzz/fuzz_util.h"
#include "sensors/live_stereo.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace wheelsight;
  const std::string path = fuzz::WriteInput("calib.yml", {reinterpret_cast<const char*>(data), size});
  return fuzz::RunAcceptingInputError([&] {
    const sensors::StereoCalibration calibration = sensors::ReadStereoCalibration(path);
    for (const cv::Mat* m : {&calibration.k1, &calibration.d1, &calibration.k2, &calibration.d2, &calibration.r,
                             &calibration.t}) {
      if (m->empty() || m->type() != CV_64F || !cv::checkRange(*m)) std::abort();
    }
    if (calibration.image_size.area() <= 1280 * 1024) {
      const sensors::StereoRectification rect = sensors::ComputeRectification(calibration);
      if (!(rect.baseline_m > 0) || !std::isfinite(rect.rectified.fx)) std::abort();
    }
  });
}
