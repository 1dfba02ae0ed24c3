#include "live/source.h"

#include <cmath>

#include "core/check.h"
#include "live/freenect.h"
#include "live/openni2.h"
#include "live/sequence.h"
#include "live/stereo.h"

namespace wheelsight::live {

LiveResult LiveResult::Frame(core::Frame frame) {
  LiveResult r;
  r.kind = Kind::kFrame;
  r.frame = std::move(frame);
  return r;
}

namespace {

LiveResult WithMessage(LiveResult::Kind kind, std::string message) {
  LiveResult r;
  r.kind = kind;
  r.message = std::move(message);
  return r;
}

}  // namespace

LiveResult LiveResult::End(std::string why) { return WithMessage(Kind::kEndOfStream, std::move(why)); }

LiveResult LiveResult::Fault(std::string message) { return WithMessage(Kind::kFault, std::move(message)); }

LiveResult LiveResult::Timeout(std::string message) { return WithMessage(Kind::kTimeout, std::move(message)); }

std::unique_ptr<LiveSource> MakeLiveSource(const std::string& spec, const LiveSourceOptions& options) {
  const size_t colon = spec.find(':');
  const std::string kind = spec.substr(0, colon);
  const std::string arg = colon == std::string::npos ? std::string() : spec.substr(colon + 1);
  const bool has_arg = colon != std::string::npos;
  if (kind == "kinect") {
    if (has_arg) core::ThrowInputError("--source", "kinect takes no argument (got '" + spec + "')");
    return std::make_unique<FreenectSource>(options.kinect_device);
  }
  if (kind == "openni2") {
    if (has_arg && arg.empty()) core::ThrowInputError("--source", "openni2: empty file name after ':'");
    return std::make_unique<OpenNi2Source>(arg, options.realtime);
  }
  if (kind == "stereo") {
    if (arg.empty()) core::ThrowInputError("--source", "stereo needs a calibration file: stereo:CALIB.yml");
    return std::make_unique<StereoSource>(arg, options);
  }
  if (kind == "sequence") {
    if (arg.empty()) core::ThrowInputError("--source", "sequence needs a folder: sequence:SEQ");
    return std::make_unique<SequenceSource>(arg, options);
  }
  core::ThrowInputError("--source", "unknown source '" + spec +
                                        "' (expected kinect, openni2[:FILE.oni], stereo:CALIB.yml or sequence:SEQ)");
}

KinectRawToDepth::KinectRawToDepth(const sensors::KinectCalibration& calibration, double depth_scale) {
  for (int raw = 0; raw < 2048; ++raw) {
    const double z = raw == core::kKinectNoReading ? 0.0 : calibration.RawToDepthM(raw);
    // Exactly what SequenceWriter (round to units) and SequenceReader
    // (convertTo with 1/scale) do, so recording and replay are lossless.
    const double units = std::isfinite(z) && z > 0 ? std::round(static_cast<float>(z) * depth_scale) : 0.0;
    cv::Mat one(1, 1, CV_16U, cv::Scalar(units > 65535.0 ? 0 : units));
    cv::Mat back;
    one.convertTo(back, CV_32F, 1.0 / depth_scale);
    lut_[raw] = back.at<float>(0, 0);
  }
}

cv::Mat KinectRawToDepth::Convert(const cv::Mat& raw) const {
  WS_CHECK(raw.type() == CV_16UC1, "raw disparity must be CV_16UC1");
  cv::Mat depth(raw.size(), CV_32F);
  for (int v = 0; v < raw.rows; ++v) {
    const uint16_t* r = raw.ptr<uint16_t>(v);
    float* d = depth.ptr<float>(v);
    for (int u = 0; u < raw.cols; ++u) d[u] = (*this)(r[u]);
  }
  return depth;
}

}  // namespace wheelsight::live
