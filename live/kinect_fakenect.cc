#include "live/kinect_fakenect.h"

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <vector>

#include "core/check.h"
#include "core/image_io.h"
#include "core/sequence.h"

namespace wheelsight::live {
namespace {

namespace fs = std::filesystem;

// Layout of libfreenect's freenect_raw_tilt_state (libfreenect.h): three
// int16 accelerometer counts, int8 tilt angle, then the tilt status enum
// (an int, 4-byte aligned): 12 bytes on every ABI Debian builds for.
struct RawTiltState {
  int16_t accelerometer_x, accelerometer_y, accelerometer_z;
  int8_t tilt_angle;
  int32_t tilt_status;
};
static_assert(sizeof(RawTiltState) == 12, "freenect_raw_tilt_state is 12 bytes");

std::string Name(char type, double t_s, const char* ext) {
  // The device clock runs at 60 MHz and wraps at 2^32.
  const uint32_t ticks = static_cast<uint32_t>(static_cast<uint64_t>(std::llround(std::max(0.0, t_s) * 60e6)) & 0xFFFFFFFFull);
  char buffer[96];
  std::snprintf(buffer, sizeof buffer, "%c-%.6f-%u.%s", type, t_s, ticks, ext);
  return buffer;
}

void WriteBytes(const fs::path& path, const std::string& header, const void* data, size_t bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(header.data(), static_cast<std::streamsize>(header.size()));
  out.write(static_cast<const char*>(data), static_cast<std::streamsize>(bytes));
  if (!out) core::ThrowInputError(path.string(), "cannot write");
}

}  // namespace

FakenectExportResult ExportFakenect(const std::string& sequence_dir, const std::string& out_dir,
                                    const FakenectExportOptions& options) {
  const core::SequenceReader reader(sequence_dir);
  reader.RequireStream("raw", "fakenect replays the 11-bit Kinect disparity");
  std::error_code error;
  fs::create_directories(out_dir, error);
  if (error) core::ThrowInputError(out_dir, "cannot create folder: " + error.message());
  fs::remove(fs::path(out_dir) / "INDEX.txt", error);  // a stale index must not survive a failed export

  FakenectExportResult result;
  std::vector<std::string> index;
  for (int i = 0; i < reader.size(); ++i) {
    const core::Frame frame = reader.ReadFrame(i);
    const double t = reader.Timestamp(i);
    const std::string where = sequence_dir + " frame " + core::FormatTimestamp(t);
    if (options.accelerometer && frame.gravity_in_cam) {
      // The accelerometer reads +1 g along +y when the device stands level
      // (libfreenect's glview shows ~(0, 9.8, 0)): the gravity direction in
      // the camera's OpenCV axes (y down), in counts.
      const Eigen::Vector3d g = frame.gravity_in_cam->normalized() * kFakenectCountsPerG;
      RawTiltState state{};
      state.accelerometer_x = static_cast<int16_t>(std::lround(g.x()));
      state.accelerometer_y = static_cast<int16_t>(std::lround(g.y()));
      state.accelerometer_z = static_cast<int16_t>(std::lround(g.z()));
      state.tilt_angle = 0;
      state.tilt_status = 0;  // TILT_STATUS_STOPPED
      const std::string name = Name('a', t, "dump");
      WriteBytes(fs::path(out_dir) / name, "", &state, sizeof state);
      index.push_back(name);
      ++result.accel_records;
    }
    const cv::Mat& raw = frame.raw_disparity;
    if (raw.empty()) core::ThrowInputError(where, "no raw disparity frame");
    if (raw.type() != CV_16UC1 || raw.cols != 640 || raw.rows != 480) {
      core::ThrowInputError(where, "raw disparity must be 640x480 16-bit (fakenect replays only that mode)");
    }
    const std::string depth_name = Name('d', t, "pgm");
    core::WriteFakenectPgm((fs::path(out_dir) / depth_name).string(), raw);
    index.push_back(depth_name);
    ++result.depth_frames;
    if (!frame.color_bgr.empty()) {
      if (frame.color_bgr.type() != CV_8UC3 || frame.color_bgr.cols != 640 || frame.color_bgr.rows != 480) {
        core::ThrowInputError(where, "rgb frame must be 640x480 8-bit colour for fakenect");
      }
      cv::Mat rgb(480, 640, CV_8UC3);
      for (int v = 0; v < 480; ++v) {
        const cv::Vec3b* in = frame.color_bgr.ptr<cv::Vec3b>(v);
        cv::Vec3b* out = rgb.ptr<cv::Vec3b>(v);
        for (int u = 0; u < 640; ++u) out[u] = cv::Vec3b(in[u][2], in[u][1], in[u][0]);
      }
      const std::string name = Name('r', t + 1e-6, "ppm");  // just after its depth frame, as the device
      WriteBytes(fs::path(out_dir) / name, "P6 640 480 255\n", rgb.data, rgb.total() * 3);
      index.push_back(name);
      ++result.rgb_frames;
    }
  }
  const fs::path tmp = fs::path(out_dir) / "INDEX.txt.tmp";
  {
    std::ofstream out(tmp);
    for (const std::string& line : index) out << line << "\n";
    if (!out) core::ThrowInputError(tmp.string(), "cannot write");
  }
  fs::rename(tmp, fs::path(out_dir) / "INDEX.txt", error);
  if (error) core::ThrowInputError(out_dir, "cannot write INDEX.txt: " + error.message());
  return result;
}

}  // namespace wheelsight::live
