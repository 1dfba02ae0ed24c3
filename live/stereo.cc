#include "live/stereo.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <set>

#include "core/check.h"
#include "core/file_io.h"
#include "core/image_io.h"
#include "live/opencv_storage_reader.h"

namespace wheelsight::live {

namespace {

// A calibration whose rectification is degenerate (zero baseline, a
// non-positive focal length, or one stereoRectify turns into NaN or 0) is
// refused, naming `where` (fuzz_stereo_calib crash-9a36891d: R and D1 with
// misspelt type tags gave a rectified fx that was not a positive number).
void CheckRectifiable(const StereoCalibration& c, const std::string& where) {
  const double baseline = cv::norm(c.t);
  if (!(baseline > 0.0) || !std::isfinite(baseline)) core::ThrowInputError(where, "key 'T': the baseline must be non-zero");
  for (const auto& [key, k] : {std::pair<const char*, const cv::Mat*>{"K1", &c.k1}, {"K2", &c.k2}}) {
    if (!(k->at<double>(0, 0) > 0.0) || !(k->at<double>(1, 1) > 0.0))
      core::ThrowInputError(where, std::string("key '") + key + "': fx and fy must be > 0");
  }
  cv::Mat r1, r2, p1, p2, q;
  try {
    cv::stereoRectify(c.k1, c.d1, c.k2, c.d2, c.image_size, c.r, c.t, r1, r2, p1, p2, q, cv::CALIB_ZERO_DISPARITY,
                      0.0, c.image_size);
  } catch (const cv::Exception&) {
    core::ThrowInputError(where, "the calibration cannot be rectified (check R, T and the intrinsics)");
  }
  const double fx = p1.at<double>(0, 0), fy = p1.at<double>(1, 1);
  if (!(fx > 0.0) || !(fy > 0.0) || !std::isfinite(fx) || !std::isfinite(fy) || !cv::checkRange(p1) ||
      !cv::checkRange(p2)) {
    core::ThrowInputError(where, "the calibration gives a degenerate rectification (rectified fx " + std::to_string(fx) +
                                     ", fy " + std::to_string(fy) + "; check R, T and the intrinsics)");
  }
}

// A matrix entry, transposed if stored as the other vector orientation, of
// `rows` x cols_min..cols_max.
cv::Mat ReadMatrix(const StorageFile& file, const std::string& path, const std::string& key, int rows, int cols_min,
                   int cols_max) {
  const StorageEntry* entry = FindStorageEntry(file, key);
  if (entry == nullptr) core::ThrowInputError(path, "missing key '" + key + "'");
  // StorageMatrix checks rows/cols (1..16) and the data count before
  // allocating (fuzz_stereo_calib crash-e7ca1c27: "rows: ZZZ...3" once made
  // OpenCV ask for 51 GB).
  cv::Mat m = StorageMatrix(path, *entry);
  // Distortion / translation vectors may be stored as a row or a column.
  if (rows == 1 && m.cols == 1) m = m.t();
  if (rows == 3 && cols_min == 1 && m.rows == 1) m = m.t();
  if (m.rows != rows || m.cols < cols_min || m.cols > cols_max) {
    ThrowStorageError(path, entry->line, key,
                      "is " + std::to_string(m.rows) + "x" + std::to_string(m.cols) + ", expected " +
                          std::to_string(rows) + "x" +
                          (cols_min == cols_max ? std::to_string(cols_min)
                                                : std::to_string(cols_min) + ".." + std::to_string(cols_max)));
  }
  return m.clone();
}

int ReadPixels(const StorageFile& file, const std::string& path, const std::string& key) {
  const StorageEntry* entry = FindStorageEntry(file, key);
  if (entry == nullptr) core::ThrowInputError(path, "missing key '" + key + "' (or image_size)");
  int value = 0;
  if (entry->kind != StorageEntry::Kind::kScalar || !ParseStorageInt(entry->values[0].text, &value)) {
    ThrowStorageError(path, entry->line, key, "must be a whole number of pixels");
  }
  return value;
}

bool IsDigits(const std::string& s) {
  return !s.empty() && std::all_of(s.begin(), s.end(), [](char c) { return c >= '0' && c <= '9'; });
}

}  // namespace

StereoCalibration ReadStereoCalibration(const std::string& path) {
  if (!std::filesystem::is_regular_file(path)) core::ThrowInputError(path, "stereo calibration file not found");
  // Our own strict reader (live/opencv_storage_reader.h), not
  // cv::FileStorage: OpenCV 4.6's YAML parser hangs on some inputs, binary
  // (fuzz_stereo_calib timeout-a0aa663a) and plain ASCII alike
  // (timeout-efe09880), and throws non-OpenCV exceptions on others
  // (crash-a4482a21). A calibration is a small plain-text file: at most
  // 1 MB of printable ASCII and white space.
  const std::string text = core::ReadTextFile(path);
  if (text.size() > (1u << 20)) core::ThrowInputError(path, "larger than 1 MB: not a stereo calibration");
  for (size_t i = 0; i < text.size(); ++i) {
    const unsigned char ch = static_cast<unsigned char>(text[i]);
    if ((ch < 0x20 && ch != '\n' && ch != '\r' && ch != '\t') || ch > 0x7e) {
      core::ThrowInputError(path, "not an OpenCV YAML/XML file (byte " + std::to_string(ch) + " at offset " +
                                      std::to_string(i) + "; expected plain ASCII text)");
    }
  }
  const StorageFile file = ParseOpenCvStorage(path, text);
  const std::set<std::string> known = {"K1", "D1", "K2", "D2", "R", "T", "image_width", "image_height", "image_size",
                                       "E", "F", "R1", "R2", "P1", "P2", "Q"};
  for (const StorageEntry& entry : file.entries) {
    if (!known.count(entry.key)) {
      ThrowStorageError(path, entry.line, "",
                        "unknown key '" + entry.key +
                            "' (expected K1 D1 K2 D2 R T and image_width/image_height or image_size)");
    }
  }
  StereoCalibration c;
  c.k1 = ReadMatrix(file, path, "K1", 3, 3, 3);
  c.d1 = ReadMatrix(file, path, "D1", 1, 4, 14);
  c.k2 = ReadMatrix(file, path, "K2", 3, 3, 3);
  c.d2 = ReadMatrix(file, path, "D2", 1, 4, 14);
  c.r = ReadMatrix(file, path, "R", 3, 3, 3);
  c.t = ReadMatrix(file, path, "T", 3, 1, 1);
  // E F R1 R2 P1 P2 Q are ignored (the rectification is recomputed) but must
  // still be well-formed matrices.
  for (const char* key : {"E", "F", "R1", "R2", "P1", "P2", "Q"}) {
    if (const StorageEntry* entry = FindStorageEntry(file, key)) (void)StorageMatrix(path, *entry);
  }
  if (const StorageEntry* size = FindStorageEntry(file, "image_size")) {
    if (FindStorageEntry(file, "image_width") != nullptr || FindStorageEntry(file, "image_height") != nullptr)
      ThrowStorageError(path, size->line, "", "give either image_size or image_width/image_height, not both");
    int wh[2] = {0, 0};
    if (size->kind != StorageEntry::Kind::kList || size->values.size() != 2 ||
        !ParseStorageInt(size->values[0].text, &wh[0]) || !ParseStorageInt(size->values[1].text, &wh[1])) {
      // (fuzz_stereo_calib crash-f98a2ccb: "[image_width 320, 240]")
      ThrowStorageError(path, size->line, "image_size", "must be [width, height] in whole pixels");
    }
    c.image_size = cv::Size(wh[0], wh[1]);
  } else {
    c.image_size = cv::Size(ReadPixels(file, path, "image_width"), ReadPixels(file, path, "image_height"));
  }
  if (c.image_size.width < 16 || c.image_size.height < 16 || c.image_size.width > core::kMaxImageEdge ||
      c.image_size.height > core::kMaxImageEdge) {
    core::ThrowInputError(path, "image size " + std::to_string(c.image_size.width) + "x" +
                                    std::to_string(c.image_size.height) + " out of range");
  }
  for (const auto& [name, k] : {std::pair<const char*, cv::Mat>{"K1", c.k1}, {"K2", c.k2}}) {
    if (!(k.at<double>(0, 0) > 0 && k.at<double>(1, 1) > 0) || k.at<double>(2, 2) != 1.0 || k.at<double>(1, 0) != 0 ||
        k.at<double>(2, 0) != 0 || k.at<double>(2, 1) != 0) {
      ThrowStorageError(path, FindStorageEntry(file, name)->line, name,
                        "is not a camera matrix [fx s cx; 0 fy cy; 0 0 1]");
    }
  }
  if (cv::norm(c.r * c.r.t() - cv::Mat::eye(3, 3, CV_64F)) > 1e-6 || cv::determinant(c.r) < 0) {
    ThrowStorageError(path, FindStorageEntry(file, "R")->line, "R", "is not a rotation matrix");
  }
  const double baseline = cv::norm(c.t);
  if (!(baseline > 0.005 && baseline < 5.0)) {
    ThrowStorageError(path, FindStorageEntry(file, "T")->line, "T",
                      "has length " + std::to_string(baseline) + "; it must be the baseline in metres (0.005..5)");
  }
  CheckRectifiable(c, path);
  return c;
}

StereoRectification ComputeRectification(const StereoCalibration& c) {
  CheckRectifiable(c, "stereo calibration");
  cv::Mat r1, r2, p1, p2, q;
  cv::stereoRectify(c.k1, c.d1, c.k2, c.d2, c.image_size, c.r, c.t, r1, r2, p1, p2, q, cv::CALIB_ZERO_DISPARITY, 0.0,
                    c.image_size);
  StereoRectification rect;
  cv::initUndistortRectifyMap(c.k1, c.d1, r1, p1, c.image_size, CV_16SC2, rect.map_left_x, rect.map_left_y);
  cv::initUndistortRectifyMap(c.k2, c.d2, r2, p2, c.image_size, CV_16SC2, rect.map_right_x, rect.map_right_y);
  rect.rectified.width = c.image_size.width;
  rect.rectified.height = c.image_size.height;
  rect.rectified.fx = p1.at<double>(0, 0);
  rect.rectified.fy = p1.at<double>(1, 1);
  rect.rectified.cx = p1.at<double>(0, 2);
  rect.rectified.cy = p1.at<double>(1, 2);
  rect.baseline_m = cv::norm(c.t);
  return rect;
}

core::Frame StereoFrame(const cv::Mat& left_bgr, const cv::Mat& right_bgr, const StereoRectification& rect,
                        const sensors::StereoMatcherOptions& matcher) {
  core::Frame frame;
  frame.sensor = "stereo";
  cv::Mat left, right;
  cv::remap(left_bgr, left, rect.map_left_x, rect.map_left_y, cv::INTER_LINEAR);
  cv::remap(right_bgr, right, rect.map_right_x, rect.map_right_y, cv::INTER_LINEAR);
  frame.color_bgr = left.channels() == 3 ? left : cv::Mat();
  if (left.channels() == 3) {
    cv::cvtColor(left, frame.left, cv::COLOR_BGR2GRAY);
    cv::cvtColor(right, frame.right, cv::COLOR_BGR2GRAY);
  } else {
    frame.left = left;
    frame.right = right;
  }
  frame.depth_camera = rect.rectified;
  frame.color_camera = rect.rectified;
  frame.baseline_m = rect.baseline_m;
  frame.disparity_px = sensors::MatchStereo(frame.left, frame.right, matcher);
  const float fb = static_cast<float>(rect.rectified.fx * rect.baseline_m);
  frame.depth_m = cv::Mat(frame.disparity_px.size(), CV_32F, cv::Scalar(0));
  for (int v = 0; v < frame.depth_m.rows; ++v) {
    const float* d = frame.disparity_px.ptr<float>(v);
    float* z = frame.depth_m.ptr<float>(v);
    for (int u = 0; u < frame.depth_m.cols; ++u) if (d[u] > 0) z[u] = fb / d[u];
  }
  return frame;
}

StereoSource::StereoSource(std::string calibration_path, const LiveSourceOptions& options)
    : calibration_path_(std::move(calibration_path)), options_(options) {
  calibration_ = ReadStereoCalibration(calibration_path_);  // bad input fails before any device is touched
  matcher_.Validate("stereo matcher");
}

void StereoSource::OpenCapture(cv::VideoCapture* capture, const std::string& device, cv::Size size) {
  bool ok = false;
  if (IsDigits(device)) {
    ok = capture->open(std::stoi(device), cv::CAP_V4L2);
  } else if (device.rfind("/dev/", 0) == 0) {
    if (!std::filesystem::exists(device)) throw LiveFault("stereo: camera " + device + " not found (unplugged?)");
    ok = capture->open(device, cv::CAP_V4L2);
  } else {
    if (!std::filesystem::is_regular_file(device)) throw LiveFault("stereo: video file " + device + " not found");
    ok = capture->open(device, cv::CAP_ANY);
    from_file_ = true;
  }
  if (!ok || !capture->isOpened()) throw LiveFault("stereo: cannot open camera " + device);
  if (!from_file_) {
    capture->set(cv::CAP_PROP_FRAME_WIDTH, size.width);
    capture->set(cv::CAP_PROP_FRAME_HEIGHT, size.height);
  }
}

void StereoSource::Open() {
  rect_ = ComputeRectification(calibration_);
  const cv::Size size = calibration_.image_size;
  side_by_side_ = !options_.stereo_side_by_side.empty();
  if (side_by_side_) {
    OpenCapture(&left_, options_.stereo_side_by_side, cv::Size(2 * size.width, size.height));
  } else {
    OpenCapture(&left_, options_.stereo_left, size);
    OpenCapture(&right_, options_.stereo_right, size);
  }
  next_index_ = 0;
  start_ = std::chrono::steady_clock::now();
}

LiveResult StereoSource::Next(double timeout_s) {
  cv::Mat left, right;
  if (side_by_side_) {
    cv::Mat both;
    if (!left_.read(both) || both.empty()) {
      if (from_file_) return LiveResult::End("end of the video (" + std::to_string(next_index_) + " frames)");
      return LiveResult::Fault("stereo: no frame from " + options_.stereo_side_by_side + " (unplugged?)");
    }
    const cv::Size want(2 * calibration_.image_size.width, calibration_.image_size.height);
    if (both.size() != want) {
      return LiveResult::Fault("stereo: side-by-side frame " + std::to_string(next_index_) + " is " +
                               std::to_string(both.cols) + "x" + std::to_string(both.rows) + ", the calibration needs " +
                               std::to_string(want.width) + "x" + std::to_string(want.height));
    }
    left = both(cv::Rect(0, 0, want.width / 2, want.height)).clone();
    right = both(cv::Rect(want.width / 2, 0, want.width / 2, want.height)).clone();
  } else {
    const bool got = left_.grab() && right_.grab();  // grab both first: closest in time
    if (!got || !left_.retrieve(left) || !right_.retrieve(right) || left.empty() || right.empty()) {
      if (from_file_) return LiveResult::End("end of the video (" + std::to_string(next_index_) + " frames)");
      return LiveResult::Fault("stereo: no frame from " + options_.stereo_left + " / " + options_.stereo_right +
                               " (unplugged?)");
    }
    for (const auto& [name, image] : {std::pair<const char*, cv::Mat>{"left", left}, {"right", right}}) {
      if (image.size() != calibration_.image_size) {
        return LiveResult::Fault(std::string("stereo: ") + name + " frame " + std::to_string(next_index_) + " is " +
                                 std::to_string(image.cols) + "x" + std::to_string(image.rows) +
                                 ", the calibration is " + std::to_string(calibration_.image_size.width) + "x" +
                                 std::to_string(calibration_.image_size.height));
      }
    }
  }
  core::Frame frame = StereoFrame(left, right, rect_, matcher_);
  frame.depth_model = DescribeDepth();
  frame.index = next_index_++;
  if (from_file_) {
    const double fps = left_.get(cv::CAP_PROP_FPS);
    frame.timestamp_s = frame.index / (fps > 0 ? fps : 30.0);
  } else {
    frame.timestamp_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  }
  return LiveResult::Frame(std::move(frame));
}

void StereoSource::Close() {
  left_.release();
  right_.release();
}

core::DepthModel StereoSource::DescribeDepth() const {
  core::DepthModel m;
  m.modality = core::DepthModality::kPassiveStereo;
  m.simulated = false;
  m.baseline_m = rect_.baseline_m;
  m.focal_px = rect_.rectified.fx;
  // Correlation stereo without a measurement of this rig: the one-sigma
  // disparity error the detectors assume for block matching (the Bumblebee2
  // model's, docs/sensors/bumblebee2.md); --depth-model replaces it.
  m.disparity_sigma_px = 0.25;
  m.noise_law = m.baseline_m > 0.0 && m.focal_px > 0.0 ? core::DepthNoiseLaw::kDisparity : core::DepthNoiseLaw::kNone;
  m.subpixel_step_px = matcher_.subpixel ? 1.0 / 16.0 : 1.0;  // StereoBM/SGBM's fixed point
  // Nearest depth the disparity search reaches; the far limit is the scene's.
  const int max_disparity = matcher_.min_disparity_px + matcher_.num_disparities - 1;
  m.range_min_m = max_disparity > 0 && m.focal_px > 0.0 ? m.focal_px * m.baseline_m / max_disparity : 0.0;
  m.frame_rate_hz = 30.0;
  m.no_return = core::NoReturnMeaning::kUnknown;  // no match = no texture, not "nothing there"
  return m;
}

core::SequenceManifest StereoSource::RecordingManifest() const {
  core::SequenceManifest m;
  m.sensor = SensorModel();
  m.depth_model = DescribeDepth();
  m.fps = 30.0;
  core::Rigid3d right_in_rig = core::Rigid3d::Identity();
  right_in_rig.translation() = Eigen::Vector3d(rect_.baseline_m, 0, 0);
  m.streams = {{"depth", rect_.rectified, core::Rigid3d::Identity()},
               {"rgb", rect_.rectified, core::Rigid3d::Identity()},
               {"left", rect_.rectified, core::Rigid3d::Identity()},
               {"right", rect_.rectified, right_in_rig},
               {"disparity", rect_.rectified, core::Rigid3d::Identity()}};
  m.sensor_parameters = {{"baseline_m", rect_.baseline_m}, {"calibration", calibration_path_}};
  nlohmann::json matcher;
  to_json(matcher, matcher_);
  m.sensor_parameters["matcher"] = matcher;
  m.extra = {{"live_source", Name()}};
  return m;
}

}  // namespace wheelsight::live
