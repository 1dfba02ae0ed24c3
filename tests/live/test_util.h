// Helpers for the live tests: run the wheelsight binary (optionally under
// Debian's fakenect wrapper), write fakenect recordings from sequences.
#pragma once

#include <libfreenect.h>
#include <sys/wait.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <opencv2/imgproc.hpp>
#include <string>

#include "core/image_io.h"
#include "core/sequence.h"
#include "tests/tools/cli_runner.h"

namespace wheelsight::testing {

inline constexpr const char* kFakenectWrapper = "/usr/bin/fakenect";
inline constexpr const char* kFakenectLibrary = "/usr/lib/x86_64-linux-gnu/fakenect/libfreenect.so.0.5";

// A path as one single-quoted shell word (the test paths hold no quotes).
inline std::string Q(const std::string& s) { return "'" + s + "'"; }

inline bool HaveFakenect() {
  return std::filesystem::exists(kFakenectWrapper) && std::filesystem::exists(kFakenectLibrary);
}

// `prefix` goes before the binary (e.g. "/usr/bin/fakenect DIR"); `args` after it.
inline CliResult RunWith(const std::string& prefix, const std::string& args) {
  static int counter = 0;
  const std::filesystem::path dir = std::filesystem::temp_directory_path();
  const std::string tag = std::to_string(::getpid()) + "_live_" + std::to_string(counter++);
  const std::filesystem::path out = dir / ("ws_cli_out_" + tag), err = dir / ("ws_cli_err_" + tag);
  const std::string command = prefix + " " + std::string(WS_WHEELSIGHT_BIN) + " " + args + " >" + out.string() +
                              " 2>" + err.string() + " </dev/null";
  const int status = std::system(command.c_str());
  CliResult result;
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  result.out = ReadFile(out);
  result.err = ReadFile(err);
  std::filesystem::remove(out);
  std::filesystem::remove(err);
  return result;
}

inline CliResult RunUnderFakenect(const std::string& recording, const std::string& args) {
  return RunWith(std::string(kFakenectWrapper) + " '" + recording + "'", args);
}

// A fakenect recording (INDEX.txt with a-, d-, r- records, as fakenect-record
// writes them) of a Kinect sequence's raw/, rgb/ and accelerometer.txt: what
// `wheelsight export --format fakenect` is to produce. Device timestamps at
// 60 MHz; wall times = sequence times + 1e9 s. Gravity goes to counts with the
// inverse of FreenectOptions' default axis mapping (accel = (-gx, gy, gz)).
inline void WriteFakenectRecording(const std::string& sequence_dir, const std::string& out_dir) {
  const core::SequenceReader reader(sequence_dir);
  std::filesystem::create_directories(out_dir);
  std::ofstream index(std::filesystem::path(out_dir) / "INDEX.txt");
  for (int i = 0; i < reader.size(); ++i) {
    const core::Frame f = reader.ReadFrame(i);
    const double t = reader.Timestamp(i);
    const unsigned ticks = static_cast<unsigned>(std::llround(t * 60.0e6));
    char wall[64];
    auto name = [&](char type, double dt, const char* ext) {
      std::snprintf(wall, sizeof(wall), "%c-%.6f-%u%s", type, 1.0e9 + t + dt, ticks, ext);
      return std::string(wall);
    };
    if (f.gravity_in_cam) {
      freenect_raw_tilt_state state{};
      const Eigen::Vector3d g = *f.gravity_in_cam * 819.0;  // FREENECT_COUNTS_PER_G
      state.accelerometer_x = static_cast<int16_t>(std::lround(-g.x()));
      state.accelerometer_y = static_cast<int16_t>(std::lround(g.y()));
      state.accelerometer_z = static_cast<int16_t>(std::lround(g.z()));
      state.tilt_angle = 0;
      const std::string a = name('a', -0.0005, ".dump");
      std::ofstream(std::filesystem::path(out_dir) / a, std::ios::binary)
          .write(reinterpret_cast<const char*>(&state), sizeof(state));
      index << a << "\n";
    }
    const std::string d = name('d', 0.0, ".pgm");
    core::WriteFakenectPgm((std::filesystem::path(out_dir) / d).string(), f.raw_disparity);
    index << d << "\n";
    if (!f.color_bgr.empty()) {
      cv::Mat rgb;
      cv::cvtColor(f.color_bgr, rgb, cv::COLOR_BGR2RGB);
      const std::string r = name('r', 0.0005, ".ppm");
      std::ofstream ppm(std::filesystem::path(out_dir) / r, std::ios::binary);
      ppm << "P6 " << rgb.cols << " " << rgb.rows << " 255\n";
      for (int v = 0; v < rgb.rows; ++v) ppm.write(reinterpret_cast<const char*>(rgb.ptr(v)), rgb.cols * 3);
      index << r << "\n";
    }
  }
}

}  // namespace wheelsight::testing
